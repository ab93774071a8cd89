"""Array-level geometry kernels for collision detection (section 2.2's ``CollisionDetection()``).

Each kernel has an exact reference written in plain numpy and a fast path with the same signature;
the tests assert they agree within one shared tolerance constant (trimesh's style):

* :func:`winding_number` -- the generalised winding number of query points with respect to a
  triangle mesh. Reference: the exact sum of solid angles (van Oosterom & Strackee), vectorised and
  chunked to bound memory (:func:`winding_number_exact`). Fast: libigl's ``fast_winding_number``
  (Barill et al. 2018, a Barnes-Hut tree; :data:`WINDING_TOLERANCE` is its error away from the
  surface).
* :func:`inside` -- ``winding > 0.5`` with bounding-box culling. Backends: ``"crossings"``
  (:func:`winding_crossings`: the signed count of crossings of a ray, exact for closed meshes,
  pure numpy, the fastest here and the default for closed meshes), ``"igl"`` (libigl's fast
  winding number; the default for open meshes when installed), ``"embree"`` (trimesh
  ``contains`` with embreex: ray parity), ``"numpy"`` (exact winding numbers, slow).
* :func:`closest_points_on_triangles` -- exact point-triangle distance (Ericson's region method,
  vectorised) searched over a KD-tree of triangle centroids, verified against a conservative bound
  so the answer is the true closest triangle (or libigl's AABB tree when installed, about twice as
  fast); :func:`closest_points_brute_force` is the reference. They agree within
  :data:`DISTANCE_TOLERANCE`.

The meshes deform every round, so no backend may rely on an acceleration structure built once: every
timing quoted in ``benchmarks/bench_detection.py`` includes the build. Accelerated libraries are
imported lazily; without them every function falls back to numpy (``"crossings"`` keeps the inside
test fast and exact without any of them).
"""

from __future__ import annotations

import functools
import os

import numpy as np
from scipy.spatial import cKDTree

from dynnet.errors import InputError, require

__all__ = [
    "DISTANCE_TOLERANCE",
    "INSIDE_BACKENDS",
    "WINDING_TOLERANCE",
    "available_backends",
    "closest_points_brute_force",
    "closest_points_on_triangles",
    "inside",
    "is_closed",
    "point_triangle_closest",
    "winding_crossings",
    "winding_number",
    "winding_number_exact",
]

#: Largest difference between the fast and the exact winding number at points farther than one
#: triangle size from the surface (libigl's Barnes-Hut approximation at beta = 2 reaches ~6e-3 on
#: the paper's scene). Also the tolerance of the naive-vs-fast tests.
WINDING_TOLERANCE = 2e-2

#: Relative tolerance (of the mesh's bounding-box diagonal, squared for squared distances) within
#: which the fast and the brute-force closest-point searches agree.
DISTANCE_TOLERANCE = 1e-9

#: Backends of :func:`inside`, in order of preference for ``backend="auto"`` (``"crossings"``
#: and ``"embree"`` count ray crossings, so ``"auto"`` uses them only on closed meshes).
INSIDE_BACKENDS = ("crossings", "igl", "embree", "numpy")

_CHUNK_PAIRS = 1 << 18  # point-triangle pairs evaluated at once: bounds memory to a few MB


# --- input checks -------------------------------------------------------------------------------


def _points(value, name: str) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    if array.ndim == 1 and array.shape == (3,):
        array = array[None, :]
    require(
        array.ndim == 2 and array.shape[1] == 3, name, array.shape, f"{name} must be (n, 3) floats"
    )
    require(bool(np.all(np.isfinite(array))), name, "non-finite", f"{name} must be finite")
    return array


def _faces(value, n_vertices: int) -> np.ndarray:
    faces = np.asarray(value)
    if faces.size == 0:
        faces = faces.reshape(0, 3)
    require(
        faces.ndim == 2 and faces.shape[1] == 3, "faces", faces.shape, "faces must be (f, 3) ints"
    )
    require(faces.dtype.kind in "iu" or faces.size == 0, "faces", faces.dtype, "faces must be ints")
    faces = faces.astype(np.int64, copy=False)
    if faces.size:
        require(
            int(faces.min()) >= 0 and int(faces.max()) < n_vertices,
            "faces",
            (int(faces.min()), int(faces.max())),
            f"face indices must lie in 0 .. {n_vertices - 1} (the vertices given)",
        )
    return faces


def _mesh_args(points, vertices, faces) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    points = _points(points, "points")
    vertices = _points(vertices, "vertices")
    faces = _faces(faces, vertices.shape[0])
    return points, vertices, faces


def _compact(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Only the vertices the faces use, with the faces renumbered (order kept)."""
    used = np.zeros(vertices.shape[0], dtype=bool)
    used[faces.reshape(-1)] = True
    if used.all():
        return vertices, faces
    ids = np.flatnonzero(used)
    remap = np.full(vertices.shape[0], -1, dtype=np.int64)
    remap[ids] = np.arange(ids.shape[0])
    return vertices[ids], remap[faces]


# --- optional accelerated libraries (imported lazily) -------------------------------------------


#: Threads libigl uses unless ``IGL_NUM_THREADS`` is already set. Its thread pool costs more than
#: it saves on meshes of a few thousand faces: on the paper's scene (2 cores) the fast winding
#: number took 2.7 ms with one thread and 4.0 ms with two (7.0 ms when other work shares the CPU).
IGL_THREADS = "1"


@functools.cache
def _import_igl():
    """The ``igl`` module, or None. Sets ``IGL_NUM_THREADS`` (see :data:`IGL_THREADS`) if unset."""
    os.environ.setdefault("IGL_NUM_THREADS", IGL_THREADS)
    try:
        import igl
    except ImportError:  # pragma: no cover - depends on the environment
        return None
    return igl


@functools.cache
def _igl_fast_winding():
    """libigl's triangle-soup fast winding number, or None.

    libigl >= 2.6 (nanobind) calls it ``fast_winding_number(V, F, Q)`` (overloaded with the
    point-cloud version); 2.2 - 2.5 (pybind11) called it ``fast_winding_number_for_meshes``.
    """
    igl = _import_igl()
    if igl is None:  # pragma: no cover - depends on the environment
        return None
    function = getattr(igl, "fast_winding_number_for_meshes", None)
    if function is None:
        function = getattr(igl, "fast_winding_number", None)
    return function


@functools.cache
def _igl_point_mesh_distance():
    """libigl's ``point_mesh_squared_distance(P, V, F) -> (sqrD, I, C)``, or None."""
    igl = _import_igl()
    if igl is None:  # pragma: no cover - depends on the environment
        return None
    return getattr(igl, "point_mesh_squared_distance", None)


@functools.cache
def _has_embree() -> bool:
    try:
        import embreex  # noqa: F401
        import trimesh  # noqa: F401
    except ImportError:  # pragma: no cover - depends on the environment
        return False
    return True


def available_backends() -> tuple[str, ...]:
    """The :func:`inside` backends usable here, best first (``"crossings"``, ``"numpy"`` always).

    >>> available_backends()[0], available_backends()[-1]
    ('crossings', 'numpy')
    """
    found = ["crossings"]
    if _igl_fast_winding() is not None:
        found.append("igl")
    if _has_embree():
        found.append("embree")
    found.append("numpy")
    return tuple(found)


# --- winding numbers ----------------------------------------------------------------------------


def winding_number_exact(points, vertices, faces) -> np.ndarray:
    """Exact generalised winding number, the sum of the faces' solid angles over 4 pi.

    Parameters
    ----------
    points : (q, 3) float
        Query points.
    vertices : (v, 3) float
        Mesh vertices.
    faces : (f, 3) int
        Triangles, counter-clockwise seen from outside.

    Returns
    -------
    (q,) float
        1 inside a closed outward-oriented mesh, 0 outside, 1/2 on its surface.

    Notes
    -----
    Each triangle's signed solid angle uses van Oosterom & Strackee's formula
    ``tan(Omega / 2) = a . (b x c) / (|a||b||c| + (a.b)|c| + (a.c)|b| + (b.c)|a|)``, with
    ``a, b, c`` the triangle's corners relative to the point. Work is chunked to at most
    ``2**18`` point-triangle pairs at a time.

    Examples
    --------
    >>> import trimesh
    >>> box = trimesh.creation.box()
    >>> winding_number_exact([[0, 0, 0], [2, 0, 0]], box.vertices, box.faces).round(12)
    array([1., 0.])
    """
    points, vertices, faces = _mesh_args(points, vertices, faces)
    out = np.zeros(points.shape[0])
    if faces.shape[0] == 0 or points.shape[0] == 0:
        return out
    triangles = vertices[faces]  # (f, 3, 3)
    step = max(1, _CHUNK_PAIRS // faces.shape[0])
    for start in range(0, points.shape[0], step):
        p = points[start : start + step, None, None, :]
        corners = triangles[None, :, :, :] - p  # (c, f, 3 corners, 3)
        a, b, c = corners[:, :, 0], corners[:, :, 1], corners[:, :, 2]
        la, lb, lc = (np.sqrt(np.einsum("...i,...i->...", x, x)) for x in (a, b, c))
        det = np.einsum("...i,...i->...", a, np.cross(b, c))
        denom = (
            la * lb * lc
            + np.einsum("...i,...i->...", a, b) * lc
            + np.einsum("...i,...i->...", a, c) * lb
            + np.einsum("...i,...i->...", b, c) * la
        )
        half = np.arctan2(det, denom)
        # A point on a triangle (coplanar, inside it) would get +-2 pi from the sign of a zero;
        # its principal value is 0, so that points on the surface get 1/2.
        half[(det == 0) & (denom < 0)] = 0.0
        out[start : start + step] = half.sum(axis=1) / (2.0 * np.pi)
    return out


def winding_number(points, vertices, faces, backend: str = "auto") -> np.ndarray:
    """Generalised winding number of ``points`` with respect to the mesh ``(vertices, faces)``.

    Parameters
    ----------
    points : (q, 3) float
    vertices : (v, 3) float
    faces : (f, 3) int
    backend : {"auto", "igl", "numpy"}
        ``"igl"``: libigl's fast winding number (Barnes-Hut; within :data:`WINDING_TOLERANCE` of
        the exact value away from the surface; its tree is rebuilt every call). ``"numpy"``: the
        exact :func:`winding_number_exact`. ``"auto"``: igl when installed, else numpy.

    Returns
    -------
    (q,) float

    Examples
    --------
    >>> import trimesh
    >>> s = trimesh.creation.icosphere(subdivisions=2)
    >>> w = winding_number([[0, 0, 0], [0, 0, 3]], s.vertices, s.faces)
    >>> bool(abs(w[0] - 1) < WINDING_TOLERANCE and abs(w[1]) < WINDING_TOLERANCE)
    True
    """
    require(backend in ("auto", "igl", "numpy"), "backend", backend, "use 'auto', 'igl' or 'numpy'")
    fast = _igl_fast_winding() if backend in ("auto", "igl") else None
    if backend == "igl" and fast is None:
        raise InputError("backend = 'igl': libigl is not installed (pip install libigl)")
    if fast is None:
        return winding_number_exact(points, vertices, faces)
    points, vertices, faces = _mesh_args(points, vertices, faces)
    if faces.shape[0] == 0 or points.shape[0] == 0:
        return np.zeros(points.shape[0])
    return _winding_igl(fast, points, *_compact(vertices, faces))


def _winding_igl(fast, points: np.ndarray, vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """libigl's fast winding number on checked, compacted arrays."""
    w = fast(
        np.ascontiguousarray(vertices, dtype=np.float64),
        np.ascontiguousarray(faces, dtype=np.int64),
        np.ascontiguousarray(points, dtype=np.float64),
    )
    return np.asarray(w, dtype=float).reshape(-1)


#: The ray of :func:`winding_crossings` points along the third row of this fixed rotation: a
#: direction aligned with no axis, grid line or symmetry plane of a mesh built by hand, so that
#: a ray through an edge or a vertex of the projection is as unlikely as for a random ray.
_RAY_FRAME = np.array(
    [
        [0.926591, -0.213484, 0.309608],
        [0.287817, 0.93634, -0.201051],
        [-0.24698, 0.278738, 0.928068],
    ]
)
_RAY_FRAME, _ = np.linalg.qr(_RAY_FRAME)  # exactly orthonormal (to rounding)
if np.linalg.det(_RAY_FRAME) < 0:  # keep it a rotation: the crossing signs rely on it
    _RAY_FRAME[0] *= -1.0


def winding_crossings(points, vertices, faces) -> np.ndarray:
    """Winding number of a closed mesh by the signed count of crossings of a ray (exact).

    Parameters
    ----------
    points : (q, 3) float
    vertices : (v, 3) float
    faces : (f, 3) int
        A closed, consistently oriented surface (:func:`is_closed`); self-intersections are fine.
        On an open mesh the count depends on the ray's direction.

    Returns
    -------
    (q,) int
        For every point, the triangles its ray leaves through minus those it enters through: the
        winding number (1 inside, 0 outside, 2 where two shells of the mesh overlap).

    Notes
    -----
    The ray is cast along a fixed generic direction (:data:`_RAY_FRAME`). Triangles and points
    are projected on the plane normal to it, triangles are binned on a uniform grid of about one
    triangle size, and each point is tested against the triangles of its cell only. The 2-D
    point-in-triangle test evaluates every edge function in a canonical vertex order and breaks
    ties by the top-left rule, so a ray through a shared edge or vertex is counted exactly once.
    Points on the surface get either neighbouring value.

    Examples
    --------
    >>> import trimesh
    >>> box = trimesh.creation.box(extents=(2, 2, 2))
    >>> winding_crossings([[0, 0, 0], [0, 0, 5], [0.999, 0.999, 0.999]], box.vertices, box.faces)
    array([1, 0, 1])
    """
    points, vertices, faces = _mesh_args(points, vertices, faces)
    return _crossings(points, vertices, faces)


def _crossings(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    m = points.shape[0]
    out = np.zeros(m, dtype=np.int64)
    if m == 0 or faces.shape[0] == 0:
        return out
    projected = vertices @ _RAY_FRAME.T
    queries = points @ _RAY_FRAME.T
    x, y, z = projected[:, 0], projected[:, 1], projected[:, 2]
    lower, upper = queries.min(axis=0), queries.max(axis=0)
    i0, i1, i2 = faces[:, 0], faces[:, 1], faces[:, 2]
    x0, x1, x2, y0, y1, y2 = x[i0], x[i1], x[i2], y[i0], y[i1], y[i2]
    xmin, xmax = np.minimum(np.minimum(x0, x1), x2), np.maximum(np.maximum(x0, x1), x2)
    ymin, ymax = np.minimum(np.minimum(y0, y1), y2), np.maximum(np.maximum(y0, y1), y2)
    zmax = np.maximum(np.maximum(z[i0], z[i1]), z[i2])
    area = (x1 - x0) * (y2 - y0) - (y1 - y0) * (x2 - x0)  # twice the projected signed area
    keep = np.flatnonzero(
        (area != 0)
        & (xmax >= lower[0])
        & (xmin <= upper[0])
        & (ymax >= lower[1])
        & (ymin <= upper[1])
        & (zmax > lower[2])
    )
    if keep.size == 0:
        return out
    xmin, xmax, ymin, ymax = xmin[keep], xmax[keep], ymin[keep], ymax[keep]

    # Uniform grid over the points' projected box, cells about one triangle wide.
    span = np.maximum(upper[:2] - lower[:2], 0.0)
    size = float(np.median(np.maximum(xmax - xmin, ymax - ymin)))
    size = max(size, float(span.max()) / 1024.0, 1e-300)
    while (span[0] // size + 1) * (span[1] // size + 1) > 4 * (keep.size + m):
        size *= 2.0
    nx, ny = int(span[0] // size) + 1, int(span[1] // size) + 1

    def cell(values, start, n):
        return np.clip(((values - start) // size).astype(np.int64), 0, n - 1)

    ix0, ix1 = cell(xmin, lower[0], nx), cell(xmax, lower[0], nx)
    iy0, iy1 = cell(ymin, lower[1], ny), cell(ymax, lower[1], ny)
    wide = ix1 - ix0 + 1
    count = wide * (iy1 - iy0 + 1)
    owner = np.repeat(np.arange(keep.size), count)
    local = np.arange(owner.size) - np.repeat(np.cumsum(count) - count, count)
    width = wide[owner]
    cells = (iy0[owner] + local // width) * nx + ix0[owner] + local % width
    order = np.argsort(cells, kind="stable")
    cell_owner = owner[order]
    cell_start = np.searchsorted(cells[order], np.arange(nx * ny + 1))

    # (point, triangle) pairs: the triangles binned in the point's cell whose box holds it.
    home = cell(queries[:, 1], lower[1], ny) * nx + cell(queries[:, 0], lower[0], nx)
    n_pairs = cell_start[home + 1] - cell_start[home]
    row = np.repeat(np.arange(m), n_pairs)
    first = np.repeat(cell_start[home] - (np.cumsum(n_pairs) - n_pairs), n_pairs)
    local_face = cell_owner[np.arange(row.size) + first]
    px, py = queries[row, 0], queries[row, 1]
    in_box = (
        (px >= xmin[local_face])
        & (px <= xmax[local_face])
        & (py >= ymin[local_face])
        & (py <= ymax[local_face])
    )
    row, px, py = row[in_box], px[in_box], py[in_box]
    face = keep[local_face[in_box]]
    tri = faces[face]
    sign = np.where(area[face] > 0, 1.0, -1.0)  # +1: the ray leaves through it

    # Edge functions, each computed from its lower vertex id to its higher one so that the two
    # triangles sharing an edge get exactly opposite values; ties by the top-left rule.
    covered = np.ones(row.size, dtype=bool)
    weights = np.empty((row.size, 3))
    for k in range(3):
        a, b = tri[:, k], tri[:, (k + 1) % 3]
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        xl, yl = x[lo], y[lo]
        value = ((x[hi] - xl) * (py - yl) - (y[hi] - yl) * (px - xl)) * np.where(
            a == lo, sign, -sign
        )
        dx, dy = (x[b] - x[a]) * sign, (y[b] - y[a]) * sign
        covered &= (value > 0) | ((value == 0) & ((dy < 0) | ((dy == 0) & (dx < 0))))
        weights[:, (k + 2) % 3] = value  # the edge opposite vertex k + 2
    row, tri, sign, weights = row[covered], tri[covered], sign[covered], weights[covered]
    height = np.einsum("pk,pk->p", weights, z[tri]) / weights.sum(axis=1)
    hit = height > queries[row, 2]
    np.add.at(out, row[hit], sign[hit].astype(np.int64))
    return out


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
        return "igl" if "igl" in available_backends() else "numpy"
    require(
        backend in INSIDE_BACKENDS, "backend", backend, f"use 'auto' or one of {INSIDE_BACKENDS}"
    )
    if backend not in available_backends():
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
        result[query] = _crossings(points[query], vertices, faces) > 0
    elif backend == "embree":
        result[query] = _inside_embree(points[query], vertices, faces)
    elif backend == "igl":
        result[query] = _winding_igl(_igl_fast_winding(), points[query], vertices, faces) > 0.5
    else:
        result[query] = winding_number_exact(points[query], vertices, faces) > 0.5
    return result


# --- closest points on triangles ----------------------------------------------------------------


def point_triangle_closest(points, a, b, c) -> tuple[np.ndarray, np.ndarray]:
    """Closest point of triangle ``abc`` to each point, row by row (Ericson, RTCD 5.1.5).

    Parameters
    ----------
    points, a, b, c : (m, 3) float
        One query point and one triangle per row.

    Returns
    -------
    barycentric : (m, 3) float
        Weights of ``a, b, c`` (non-negative, summing to 1).
    closest : (m, 3) float
        ``barycentric[:, 0] a + barycentric[:, 1] b + barycentric[:, 2] c``.

    Notes
    -----
    Ericson's Voronoi-region tests, evaluated for all rows at once; where several regions claim a
    row, the first in Ericson's order wins: vertex A, vertex B, edge AB, vertex C, edge AC,
    edge BC, face. Rows of (nearly) degenerate triangles (``sin`` of the angle at ``a`` below
    ``1e-5``), where rounding leaves the region tests undecided, take the closest point of the
    three edges instead (off by at most the sliver's height).

    Examples
    --------
    >>> tri = np.array([[0.0, 0, 0]]), np.array([[1.0, 0, 0]]), np.array([[0.0, 1, 0]])
    >>> bary, closest = point_triangle_closest([[0.25, 0.25, 2.0]], *tri)
    >>> bary, closest
    (array([[0.5 , 0.25, 0.25]]), array([[0.25, 0.25, 0.  ]]))
    """
    p, a, b, c = (np.asarray(x, dtype=float).reshape(-1, 3) for x in (points, a, b, c))

    def dot(x, y):
        return np.einsum("ij,ij->i", x, y)

    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = dot(ab, ap), dot(ac, ap)
    bp = p - b
    d3, d4 = dot(ab, bp), dot(ac, bp)
    cp = p - c
    d5, d6 = dot(ab, cp), dot(ac, cp)
    va = d3 * d6 - d5 * d4
    vb = d5 * d2 - d1 * d6
    vc = d1 * d4 - d3 * d2

    bary = np.empty((p.shape[0], 3))
    with np.errstate(divide="ignore", invalid="ignore"):
        # Face region (lowest priority): written first, overwritten by the others.
        denom = va + vb + vc
        v = np.where(denom != 0, vb / np.where(denom != 0, denom, 1.0), 0.0)
        w = np.where(denom != 0, vc / np.where(denom != 0, denom, 1.0), 0.0)
        bary[:, 0], bary[:, 1], bary[:, 2] = 1.0 - v - w, v, w

        def assign(mask, u0, u1, u2):
            bary[mask, 0], bary[mask, 1], bary[mask, 2] = u0[mask], u1[mask], u2[mask]

        zero, one = np.zeros_like(d1), np.ones_like(d1)

        def ratio(num, den):
            return np.where(den != 0, num / np.where(den != 0, den, 1.0), 0.0)

        # Edge BC.
        t = ratio(d4 - d3, (d4 - d3) + (d5 - d6))
        assign((va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0), zero, 1.0 - t, t)
        # Edge AC.
        t = ratio(d2, d2 - d6)
        assign((vb <= 0) & (d2 >= 0) & (d6 <= 0), 1.0 - t, zero, t)
        # Vertex C.
        assign((d6 >= 0) & (d5 <= d6), zero, zero, one)
        # Edge AB.
        t = ratio(d1, d1 - d3)
        assign((vc <= 0) & (d1 >= 0) & (d3 <= 0), 1.0 - t, t, zero)
        # Vertex B.
        assign((d3 >= 0) & (d4 <= d3), zero, one, zero)
        # Vertex A (highest priority).
        assign((d1 <= 0) & (d2 <= 0), one, zero, zero)
    # A (nearly) degenerate triangle leaves va, vb, vc at rounding level with random signs, so no
    # region may claim a row and the face formula is garbage: take its nearest edge instead.
    normal = np.cross(ab, ac)
    sliver = dot(normal, normal) <= 1e-10 * dot(ab, ab) * dot(ac, ac)  # sin(angle A) <= 1e-5
    bad = sliver | ~np.all(np.isfinite(bary) & (bary >= -1e-9) & (bary <= 1 + 1e-9), axis=1)
    if bad.any():
        bary[bad] = _nearest_edge(p[bad], a[bad], b[bad], c[bad])
    np.clip(bary, 0.0, 1.0, out=bary)
    bary /= bary.sum(axis=1, keepdims=True)
    closest = bary[:, 0:1] * a + bary[:, 1:2] * b + bary[:, 2:3] * c
    return bary, closest


def _nearest_edge(p, a, b, c) -> np.ndarray:
    """Barycentrics of the closest point on the three edges (segments) of each triangle."""
    best = np.full(p.shape[0], np.inf)
    bary = np.zeros((p.shape[0], 3))
    for i, j in ((0, 1), (0, 2), (1, 2)):
        start, stop = (a, b, c)[i], (a, b, c)[j]
        edge = stop - start
        length2 = np.einsum("ij,ij->i", edge, edge)
        t = np.einsum("ij,ij->i", p - start, edge) / np.where(length2 > 0, length2, 1.0)
        t = np.clip(np.where(length2 > 0, t, 0.0), 0.0, 1.0)
        diff = p - (start + t[:, None] * edge)
        d2 = np.einsum("ij,ij->i", diff, diff)
        better = d2 < best
        best[better] = d2[better]
        bary[better] = 0.0
        bary[better, i] = 1.0 - t[better]
        bary[better, j] = t[better]
    return bary


def _pair_distances(points, triangles, rows, face_ids):
    """Squared distances, barycentrics and closest points of the pairs (rows[i], face_ids[i])."""
    tri = triangles[face_ids]
    p = points[rows]
    bary, closest = point_triangle_closest(p, tri[:, 0], tri[:, 1], tri[:, 2])
    diff = p - closest
    return np.einsum("ij,ij->i", diff, diff), bary, closest


def _best_per_row(n_rows, rows, face_ids, d2, bary, closest):
    """Per row, the pair with the smallest distance (ties: the smallest face index).

    ``rows`` must be sorted (pairs grouped by row) and every row in ``0 .. n_rows - 1`` present.
    """
    starts = np.flatnonzero(np.r_[True, rows[1:] != rows[:-1]])
    least = np.minimum.reduceat(d2, starts)[rows]
    candidate = np.where(d2 == least, face_ids, np.iinfo(np.int64).max)
    smallest = np.minimum.reduceat(candidate, starts)[rows]
    hit = np.flatnonzero(candidate == smallest)
    pick = hit[np.r_[True, rows[hit][1:] != rows[hit][:-1]]]
    return face_ids[pick], bary[pick], closest[pick], d2[pick]


def closest_points_brute_force(points, vertices, faces, candidate_faces=None):
    """Reference for :func:`closest_points_on_triangles`: every point against every triangle.

    Same signature and result; ``candidate_faces`` is accepted and ignored (every face is tried).
    Chunked to at most ``2**18`` pairs at a time.

    Examples
    --------
    >>> import trimesh
    >>> box = trimesh.creation.box(extents=(2, 2, 2))
    >>> face, bary, closest, d2 = closest_points_brute_force([[0, 0, 3]], box.vertices, box.faces)
    >>> closest, d2
    (array([[0., 0., 1.]]), array([4.]))
    """
    points, vertices, faces = _mesh_args(points, vertices, faces)
    require(faces.shape[0] > 0, "faces", faces.shape, "need at least one triangle")
    triangles = vertices[faces]
    q, f = points.shape[0], faces.shape[0]
    face = np.empty(q, dtype=np.int64)
    bary = np.empty((q, 3))
    closest = np.empty((q, 3))
    d2 = np.empty(q)
    step = max(1, _CHUNK_PAIRS // f)
    for start in range(0, q, step):
        stop = min(q, start + step)
        rows = np.repeat(np.arange(stop - start), f)
        ids = np.tile(np.arange(f), stop - start)
        pd2, pbary, pclosest = _pair_distances(points[start:stop], triangles, rows, ids)
        best = _best_per_row(stop - start, rows, ids, pd2, pbary, pclosest)
        face[start:stop], bary[start:stop], closest[start:stop], d2[start:stop] = best
    return face, bary, closest, d2


def closest_points_on_triangles(
    points, vertices, faces, candidate_faces=None, backend: str = "auto"
):
    """The closest point on the mesh ``(vertices, faces)`` to each query point, exactly.

    Parameters
    ----------
    points : (q, 3) float
        Query points.
    vertices : (v, 3) float
    faces : (f, 3) int
        Any triangles (a soup is fine; no orientation or closure needed).
    candidate_faces : (q, m) int, optional
        Per-query hints, e.g. last round's closest triangle (contacts move little between rounds).
        They only tighten the search radius below; the result is the true closest triangle
        whatever the hints. Ignored by the ``"igl"`` backend.
    backend : {"auto", "igl", "numpy"}
        ``"numpy"``: the KD-tree search below. ``"igl"``: libigl's ``point_mesh_squared_distance``
        (an AABB tree, rebuilt every call; about twice as fast on the paper's scene), its closest
        points re-projected by :func:`point_triangle_closest` for the barycentric weights.
        ``"auto"``: igl when installed, else numpy.

    Returns
    -------
    face_index : (q,) int
        The closest triangle (on exact ties: the smallest index with ``"numpy"``, any of them
        with ``"igl"``).
    barycentric : (q, 3) float
        Weights of that triangle's corners giving the closest point.
    closest : (q, 3) float
    squared_distance : (q,) float

    Notes
    -----
    A KD-tree over the triangles' centroids picks the candidates. With ``r`` the largest distance
    from a triangle's centroid to its corners, a triangle at distance ``d`` from a point has its
    centroid within ``d + r``. The triangle of the nearest centroid (and the hints) give an upper
    bound ``u`` of the closest distance, so every triangle with a centroid within ``u + r`` is tried
    (the ``32`` nearest centroids first, four times more for the points that need more), and of
    those the ones within ``u + r_t`` (``r_t`` the triangle's own radius): the closest triangle is
    among them. Each point-triangle distance is Ericson's
    (:func:`point_triangle_closest`).

    Examples
    --------
    >>> import trimesh
    >>> box = trimesh.creation.box(extents=(2, 2, 2))
    >>> face, bary, closest, d2 = closest_points_on_triangles(
    ...     [[0, 0, 3], [0.5, 0, 0]], box.vertices, box.faces)
    >>> closest, d2
    (array([[0., 0., 1.],
           [1., 0., 0.]]), array([4.  , 0.25]))
    """
    require(backend in ("auto", "igl", "numpy"), "backend", backend, "use 'auto', 'igl' or 'numpy'")
    points, vertices, faces = _mesh_args(points, vertices, faces)
    require(faces.shape[0] > 0, "faces", faces.shape, "need at least one triangle")
    q, f = points.shape[0], faces.shape[0]
    if q == 0:
        return np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0)
    triangles = vertices[faces]
    if backend in ("auto", "igl"):
        distance = _igl_point_mesh_distance()
        if distance is not None:
            _, face, closest = distance(
                np.ascontiguousarray(points), np.ascontiguousarray(vertices), faces
            )
            face = np.asarray(face, dtype=np.int64).reshape(-1)
            tri = triangles[face]
            bary, closest = point_triangle_closest(closest, tri[:, 0], tri[:, 1], tri[:, 2])
            diff = points - closest
            return face, bary, closest, np.einsum("ij,ij->i", diff, diff)
        if backend == "igl":
            raise InputError("backend = 'igl': libigl is not installed (pip install libigl)")
    centroids = triangles.sum(axis=1) / 3.0
    spread = triangles - centroids[:, None, :]
    face_radius = np.sqrt(np.einsum("fcx,fcx->fc", spread, spread).max(axis=1))
    radius = float(face_radius.max())
    tree = cKDTree(centroids, balanced_tree=False, compact_nodes=False)

    # Upper bound u of each point's closest distance: its nearest centroid's triangle, the hints.
    _, nearest = tree.query(points, k=1)
    first = nearest.reshape(q, 1).astype(np.int64)
    if candidate_faces is not None:
        hints = np.asarray(candidate_faces)
        if hints.ndim == 1:
            hints = hints[:, None]
        require(
            hints.ndim == 2 and hints.shape[0] == q and hints.dtype.kind in "iu",
            "candidate_faces",
            hints.shape,
            "candidate_faces must be (q, m) face indices, one row per query point",
        )
        require(
            hints.size == 0 or (int(hints.min()) >= 0 and int(hints.max()) < f),
            "candidate_faces",
            (int(hints.min()), int(hints.max())) if hints.size else (),
            f"candidate faces must lie in 0 .. {f - 1}",
        )
        first = np.concatenate([first, hints.astype(np.int64)], axis=1)
    rows = np.repeat(np.arange(q), first.shape[1])
    d2, _, _ = _pair_distances(points, triangles, rows, first.reshape(-1))
    upper = np.sqrt(d2.reshape(q, -1).min(axis=1))
    # A relative slack keeps the search radius conservative under rounding.
    scale = float(np.ptp(centroids, axis=0).max()) + radius
    reach = upper + radius + 1e-9 * scale

    # Every triangle with a centroid within u + r (the nearest 32 centroids first; 4x more, as
    # often as needed, for the points whose radius holds more), then only those within u + r_t
    # (the triangle's own radius).
    pair_rows, pair_faces = [], []
    todo = np.arange(q)
    width = 32
    while todo.size:
        width = min(width, f)
        dist, ids = tree.query(points[todo], k=width, distance_upper_bound=float(reach[todo].max()))
        dist, ids = dist.reshape(todo.size, width), ids.reshape(todo.size, width)
        complete = (dist[:, -1] > reach[todo]) | (width == f)
        within = dist[complete] <= reach[todo[complete], None]  # drops "missing" (inf, index f)
        r_local, c_local = np.nonzero(within)
        chosen = ids[complete][r_local, c_local].astype(np.int64)
        bound = upper[todo[complete]][r_local] + face_radius[chosen] + 1e-9 * scale
        own = dist[complete][r_local, c_local] <= bound
        pair_rows.append(todo[complete][r_local[own]])
        pair_faces.append(chosen[own])
        todo = todo[~complete]
        width *= 4
    pair_rows = np.concatenate(pair_rows)
    pair_faces = np.concatenate(pair_faces)
    order = np.argsort(pair_rows, kind="stable")
    pair_rows, pair_faces = pair_rows[order], pair_faces[order]
    d2, bary, closest = _pair_distances(points, triangles, pair_rows, pair_faces)
    return _best_per_row(q, pair_rows, pair_faces, d2, bary, closest)
