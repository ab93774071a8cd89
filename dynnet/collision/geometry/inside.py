"""Inside tests: ``winding > 0.5`` or ray crossings, culled to the mesh's bounding box, with the
choice of backend."""

from __future__ import annotations

import numpy as np

from dynnet.collision.geometry import backends, winding
from dynnet.collision.geometry._inputs import _compact, _mesh_args
from dynnet.errors import InputError, require

#: Backends of :func:`inside`, in order of preference for ``backend="auto"`` (``"crossings"``
#: and ``"embree"`` count ray crossings, so ``"auto"`` uses them only on closed meshes).
INSIDE_BACKENDS = ("crossings", "igl", "embree", "numpy")


def _inside_embree(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """trimesh ``contains`` (ray parity through embreex) on checked, compacted arrays."""
    import trimesh

    mesh = trimesh.Trimesh(vertices, faces, process=False, validate=False)
    return np.asarray(mesh.contains(points), dtype=bool)


def bounding_box(vertices, faces=None, pad: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """``(lower, upper)`` corners of the box around the vertices the faces use (all if None)."""
    vertices = np.asarray(vertices, dtype=float)
    used = vertices if faces is None else _compact(vertices, np.asarray(faces, dtype=np.int64))[0]
    if used.shape[0] == 0:
        return np.full(3, np.inf), np.full(3, -np.inf)
    return used.min(axis=0) - pad, used.max(axis=0) + pad


def in_box(points: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """``(q,)`` bool: the points inside the closed box ``[lower, upper]``."""
    return np.all((points >= lower) & (points <= upper), axis=1)


def inside(points, vertices, faces, backend: str = "auto", cull: bool = True) -> np.ndarray:
    """``(q,)`` bool: the points inside the closed mesh ``(vertices, faces)`` (winding > 1/2).

    Parameters
    ----------
    points : (q, 3) float
    vertices : (v, 3) float
    faces : (f, 3) int
        An outward-oriented surface. The ray backends (``"crossings"``, ``"embree"``) need it
        closed; the winding-number backends degrade gracefully on holes.
    backend : {"auto", "crossings", "igl", "embree", "numpy"}
        ``"crossings"``: the signed count of crossings of a ray (:func:`winding_crossings`),
        exact and pure numpy. ``"igl"``: libigl's fast winding number. ``"embree"``: trimesh
        ``contains`` (ray parity with embreex). ``"numpy"``: the exact winding number (slow).
        ``"auto"``: ``"crossings"`` when the mesh is closed (:func:`is_closed`), else ``"igl"``
        when installed, else ``"numpy"``.
    cull : bool
        Points outside the mesh's axis-aligned bounding box are outside without any query.
        ``False`` queries every point (for benchmarks).

    Returns
    -------
    (q,) bool

    Examples
    --------
    >>> import trimesh
    >>> box = trimesh.creation.box(extents=(2, 2, 2))
    >>> inside([[0, 0, 0], [0.9, 0.9, -0.9], [1.5, 0, 0]], box.vertices, box.faces)
    array([ True,  True, False])
    """
    require(
        backend == "auto" or backend in INSIDE_BACKENDS,
        "backend",
        backend,
        f"use 'auto' or one of {INSIDE_BACKENDS}",
    )
    points, vertices, faces = _mesh_args(points, vertices, faces)
    if faces.shape[0] == 0 or points.shape[0] == 0:
        return np.zeros(points.shape[0], dtype=bool)
    vertices, faces = _compact(vertices, faces)
    backend = resolve_backend(backend, closed=is_closed(faces) if backend == "auto" else True)
    return inside_compact(points, vertices, faces, backend, cull)


def is_closed(faces) -> bool:
    """True when every directed edge of ``faces`` is matched by the opposite edge of another face.

    That is a closed, consistently oriented surface (self-intersections allowed): the signed count
    of ray crossings is then its winding number.

    >>> import trimesh
    >>> box = trimesh.creation.box()
    >>> is_closed(box.faces), is_closed(box.faces[1:])
    (True, False)
    """
    faces = np.asarray(faces, dtype=np.int64)
    if faces.size == 0:
        return False
    tail = faces.reshape(-1)
    head = faces[:, [1, 2, 0]].reshape(-1)
    n = int(faces.max()) + 1
    return bool(np.array_equal(np.sort(tail * n + head), np.sort(head * n + tail)))


def resolve_backend(backend: str, closed: bool = True) -> str:
    """The :func:`inside` backend ``backend`` stands for here; raises if it is unavailable.

    ``"auto"`` is ``"crossings"`` for a ``closed`` mesh, else the first winding-number backend.
    """
    if backend == "auto":
        if closed:
            return "crossings"
        return "igl" if "igl" in backends.available_backends() else "numpy"
    require(
        backend in INSIDE_BACKENDS, "backend", backend, f"use 'auto' or one of {INSIDE_BACKENDS}"
    )
    if backend not in backends.available_backends():
        raise InputError(f"backend = {backend!r}: its library is not installed")
    return backend


def inside_compact(
    points: np.ndarray, vertices: np.ndarray, faces: np.ndarray, backend: str, cull: bool = True
) -> np.ndarray:
    """:func:`inside` without the checks, for callers that already hold checked arrays.

    ``points`` ``(q, 3)`` and ``vertices`` ``(v, 3)`` finite float arrays, ``faces`` ``(f, 3)``
    int64 using every vertex (see :func:`bounding_box`), ``backend`` one of
    :func:`available_backends` (not ``"auto"``).
    """
    result = np.zeros(points.shape[0], dtype=bool)
    if faces.shape[0] == 0 or points.shape[0] == 0:
        return result
    if cull:
        lower, upper = vertices.min(axis=0), vertices.max(axis=0)
        query = np.flatnonzero(in_box(points, lower, upper))
    else:
        query = np.arange(points.shape[0])
    if query.size == 0:
        return result
    if backend == "crossings":
        result[query] = winding._crossings(points[query], vertices, faces) > 0
    elif backend == "embree":
        result[query] = _inside_embree(points[query], vertices, faces)
    elif backend == "igl":
        result[query] = (
            winding._winding_igl(backends._igl_fast_winding(), points[query], vertices, faces) > 0.5
        )
    else:
        result[query] = winding.winding_number_exact(points[query], vertices, faces) > 0.5
    return result
