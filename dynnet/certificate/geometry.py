"""Exact geometry kernels of the result certificate.

The certificate judges a run's final state without trusting the solver, so these kernels share
nothing with the collision detector (they import numpy and scipy only) and every sign they decide
is exact:

* :func:`check_closed` -- refuse a triangle mesh that is not closed and consistently oriented.
* :func:`winding_number` and :func:`inside` -- the exact integer winding number of points with
  respect to a closed mesh, by signed crossings of the ray from each point in the +z direction.
* :func:`distance_to_surface` -- the unsigned distance from points to a mesh and the closest face.
* :func:`edge_triangle_crossings` -- the (edge, face) pairs where a closed segment of one mesh meets
  a closed triangle of another.
* :func:`surface_edges` -- the undirected edges of a triangle mesh, to feed the crossings.

Exact predicates
----------------
Every decision is the sign of an orientation determinant of float64 coordinates, ``orient2d`` (a
2x2 determinant of coordinate differences) or ``orient3d`` (3x3). Each is first evaluated in
float64 with Shewchuk's static error bound (``|det| > (3 + 16 eps) eps * permanent`` in 2D,
``(7 + 56 eps) eps * permanent`` in 3D, eps = 2**-53, plus an absolute ``1e-200`` that covers
underflow); the few determinants within the bound are recomputed exactly with Python integers
(every float64 is an integer times a power of two, so scaling a batch by its smallest power of two
makes the arithmetic exact). Coordinates must be finite with magnitude at most ``1e90`` (the
underflow argument needs a bound; real meshes are far inside it).

Degenerate cases
----------------
* **Inside test.** A query point ``p`` is classified exactly as the point
  ``p + (e, e**2, e**3)`` for an infinitesimal ``e > 0`` (simulation of simplicity). That point
  lies on no surface and its +z ray meets no edge or vertex, so a ray through an edge or a vertex,
  or a point exactly on the surface, still gives the winding number of one well-defined point:
  parity is always consistent. A point exactly on a face is inside when the first nonzero
  component (in the order x, y, z) of that face's outward normal is negative, outside when it is
  positive; on an edge or a vertex, as its displaced point lies. The bit of a point exactly on
  the surface therefore says little; its :func:`distance_to_surface` (zero) is what a
  certificate should judge.
* **Crossings.** The closed segment and the closed triangle are tested for any common point:
  touching (an endpoint on the triangle, the segment through a vertex or an edge) counts, and a
  segment coplanar with a triangle counts when the two overlap or touch in their plane
  (conservative: a coplanar contact is reported as a crossing). Degenerate (zero-area) triangles
  are the union of their edges; degenerate segments are points.
* **Distance.** Floating-point (not exact) evaluation of the exact formula: the distance to the
  plane when the projection falls inside the triangle, else to the nearest edge. A point exactly
  on the surface gets a distance at rounding level.

Examples
--------
>>> import numpy as np
>>> import trimesh
>>> box = trimesh.creation.box()
>>> inside([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]], box.vertices, box.faces).tolist()
[True, False]
"""

from __future__ import annotations

from itertools import chain

import numpy as np
from scipy.spatial import cKDTree

__all__ = [
    "MAX_COORDINATE",
    "check_closed",
    "distance_to_surface",
    "edge_triangle_crossings",
    "inside",
    "surface_edges",
    "winding_number",
]

#: Largest accepted magnitude of a coordinate (the floating-point filters' underflow argument).
MAX_COORDINATE = 1e90

_EPS = 2.0**-53
_ERR2 = (3.0 + 16.0 * _EPS) * _EPS  # Shewchuk's ccwerrboundA
_ERR3 = (7.0 + 56.0 * _EPS) * _EPS  # Shewchuk's o3derrboundA
_UNDERFLOW = 1e-200  # absolute slack: bounds the error of underflowed products for |x| <= 1e90
_NEAREST = 4  # centroids whose triangles give the first upper bound of a distance


# --- input checks -------------------------------------------------------------------------------


def _coordinates(value, name: str) -> np.ndarray:
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name} must be an (n, 3) array of floats, got {value!r}") from error
    if array.ndim != 2 or array.shape[1] != 3:
        raise ValueError(f"{name} must have shape (n, 3), got shape {array.shape}")
    bad = ~(np.abs(array) <= MAX_COORDINATE)
    if bad.any():
        row = int(np.flatnonzero(bad.any(axis=1))[0])
        raise ValueError(
            f"{name}[{row}] = {array[row].tolist()}: coordinates must be finite with magnitude "
            f"at most {MAX_COORDINATE:g}"
        )
    return np.ascontiguousarray(array)


def _indices(value, name: str, width: int, n_vertices: int | None) -> np.ndarray:
    array = np.asarray(value)
    if array.size == 0:
        array = array.reshape(0, width)
    if array.ndim != 2 or array.shape[1] != width:
        raise ValueError(f"{name} must have shape (m, {width}), got shape {array.shape}")
    if not (np.issubdtype(array.dtype, np.integer) or array.size == 0):
        raise ValueError(f"{name} must hold integer vertex indices, got dtype {array.dtype}")
    array = array.astype(np.int64)
    limit = n_vertices if n_vertices is not None else np.iinfo(np.int32).max
    bad = (array < 0) | (array >= limit)
    if bad.any():
        row = int(np.flatnonzero(bad.any(axis=1))[0])
        raise ValueError(
            f"{name}[{row}] = {array[row].tolist()}: vertex indices must be in [0, {limit})"
        )
    return array


# --- exact arithmetic ---------------------------------------------------------------------------


def _exact_integers(x: np.ndarray) -> np.ndarray:
    """Float array -> object array of Python ints equal to ``x * 2**k`` for one integer k."""
    mantissa, exponent = np.frexp(x)
    m = (mantissa * 2.0**53).astype(np.int64)  # exact: |mantissa| in [0.5, 1)
    e = exponent.astype(np.int64)
    nonzero = m != 0
    shift = np.where(nonzero, e - (e[nonzero].min() if nonzero.any() else 0), 0)
    return np.left_shift(m.astype(object), shift.astype(object))


def _sign(x: np.ndarray) -> np.ndarray:
    return (x > 0).astype(np.int8) - (x < 0).astype(np.int8)


def _exact_orient2d(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Exact sign of ``(bx - ax)(cy - ay) - (by - ay)(cx - ax)``; a, b, c: (m, 2)."""
    A, B, C = _exact_integers(np.stack([a, b, c]))
    det = (B[:, 0] - A[:, 0]) * (C[:, 1] - A[:, 1]) - (B[:, 1] - A[:, 1]) * (C[:, 0] - A[:, 0])
    return _sign(det)


def _exact_orient3d(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Exact sign of ``(d - a) . ((b - a) x (c - a))``; a, b, c, d: (m, 3)."""
    A, B, C, D = _exact_integers(np.stack([a, b, c, d]))
    u, v, w = B - A, C - A, D - A
    det = (
        w[:, 0] * (u[:, 1] * v[:, 2] - u[:, 2] * v[:, 1])
        + w[:, 1] * (u[:, 2] * v[:, 0] - u[:, 0] * v[:, 2])
        + w[:, 2] * (u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])
    )
    return _sign(det)


def _orient2d(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Exact sign of ``(bx - ax)(cy - ay) - (by - ay)(cx - ax)`` (counter-clockwise > 0).

    a, b, c : (m, 2) float. Returns (m,) int8 in {-1, 0, 1}.
    """
    left = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1])
    right = (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    det = left - right
    sign = _sign(det)
    unsure = np.flatnonzero(~(np.abs(det) > _ERR2 * (np.abs(left) + np.abs(right)) + _UNDERFLOW))
    if len(unsure):
        sign[unsure] = _exact_orient2d(a[unsure], b[unsure], c[unsure])
    return sign


def _normals(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Float ``(b - a) x (c - a)`` and its permanent (|products| summed per component), (m, 3)."""
    u, v = b - a, c - a
    pairs = (
        (u[:, 1] * v[:, 2], u[:, 2] * v[:, 1]),
        (u[:, 2] * v[:, 0], u[:, 0] * v[:, 2]),
        (u[:, 0] * v[:, 1], u[:, 1] * v[:, 0]),
    )
    normal = np.stack([x - y for x, y in pairs], axis=1)
    permanent = np.stack([np.abs(x) + np.abs(y) for x, y in pairs], axis=1)
    return normal, permanent


def _side(a, normal, permanent, d, exact_args) -> np.ndarray:
    """Exact sign of ``(d - a) . normal`` where ``normal, permanent = _normals(a, b, c)``.

    ``exact_args(rows) -> (a, b, c, d)`` gives the float corners for the exact fallback.
    """
    w = d - a
    det = w[:, 0] * normal[:, 0] + w[:, 1] * normal[:, 1] + w[:, 2] * normal[:, 2]
    perm = np.abs(w[:, 0]) * permanent[:, 0]
    perm += np.abs(w[:, 1]) * permanent[:, 1]
    perm += np.abs(w[:, 2]) * permanent[:, 2]
    sign = _sign(det)
    unsure = np.flatnonzero(~(np.abs(det) > _ERR3 * perm + _UNDERFLOW))
    if len(unsure):
        sign[unsure] = _exact_orient3d(*exact_args(unsure))
    return sign


def _orient3d(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Exact sign of ``(d - a) . ((b - a) x (c - a))``; a, b, c, d: (m, 3). Returns (m,) int8."""
    normal, permanent = _normals(a, b, c)
    return _side(a, normal, permanent, d, lambda r: (a[r], b[r], c[r], d[r]))


# --- broad phase --------------------------------------------------------------------------------

_MAX_CELLS_PER_AXIS = 1 << 20


def _cell_of(x: np.ndarray, origin: np.ndarray, inverse: float, dims: np.ndarray) -> np.ndarray:
    """Integer cell coordinates of points x (k, d): monotone in each coordinate."""
    return np.clip(np.floor((x - origin) * inverse), 0, dims - 1).astype(np.int64)


def _cell_entries(lo, hi, origin, inverse, dims) -> tuple[np.ndarray, np.ndarray]:
    """(box index, cell key) for every grid cell each box (lo, hi) overlaps."""
    i0 = _cell_of(lo, origin, inverse, dims)
    count = _cell_of(hi, origin, inverse, dims) - i0 + 1
    total = count.prod(axis=1)
    box = np.repeat(np.arange(len(lo)), total)
    local = np.arange(len(box)) - np.repeat(np.cumsum(total) - total, total)
    key = np.zeros(len(box), dtype=np.int64)
    stride = 1
    for axis in range(lo.shape[1]):
        c = count[box, axis]
        key += (i0[box, axis] + local % c) * stride
        local //= c
        stride *= int(dims[axis])
    return box, key


def _box_pairs(lo1, hi1, lo2, hi2) -> tuple[np.ndarray, np.ndarray]:
    """All (i, j) with closed box i of set 1 overlapping closed box j of set 2, each pair once.

    Boxes are (k, d) arrays of lower and upper corners (d = 2 or 3). A uniform grid: every box is
    entered in the cells it overlaps, boxes of the two sets meet in common cells, and a pair is
    kept only in the cell of the lower corner of the two boxes' intersection (which both boxes
    overlap, because the cell index is monotone), so no pair is reported twice.
    """
    empty = np.zeros(0, dtype=np.int64)
    if not len(lo1) or not len(lo2):
        return empty, empty
    origin = np.minimum(lo1.min(axis=0), lo2.min(axis=0))
    span = float((np.maximum(hi1.max(axis=0), hi2.max(axis=0)) - origin).max())
    extent = 0.5 * (float((hi1 - lo1).max(axis=1).mean()) + float((hi2 - lo2).max(axis=1).mean()))
    size = max(extent, span / _MAX_CELLS_PER_AXIS, np.finfo(float).tiny)
    inverse = 1.0 / size
    dims = np.minimum(np.floor(span * inverse).astype(np.int64) + 1, _MAX_CELLS_PER_AXIS)
    dims = np.full(lo1.shape[1], dims, dtype=np.int64)
    box1, key1 = _cell_entries(lo1, hi1, origin, inverse, dims)
    box2, key2 = _cell_entries(lo2, hi2, origin, inverse, dims)
    order = np.argsort(key2, kind="stable")
    key2, box2 = key2[order], box2[order]
    start = np.searchsorted(key2, key1, side="left")
    count = np.searchsorted(key2, key1, side="right") - start
    n = int(count.sum())
    if not n:
        return empty, empty
    i = np.repeat(box1, count)
    j = box2[np.repeat(start - np.cumsum(count) + count, count) + np.arange(n)]
    key = np.repeat(key1, count)
    lower = np.maximum(lo1[i], lo2[j])
    keep = np.all(lower <= np.minimum(hi1[i], hi2[j]), axis=1)
    cell = _cell_of(lower, origin, inverse, dims)
    stride = np.cumprod(np.concatenate([[1], dims[:-1]]))
    keep &= (cell * stride).sum(axis=1) == key
    return i[keep], j[keep]


# --- meshes -------------------------------------------------------------------------------------


def check_closed(faces) -> None:
    """Raise ValueError unless a triangle mesh is closed and consistently oriented.

    Closed and consistently oriented: every undirected edge is used by exactly two faces, once in
    each direction (every directed edge ``(u, v)`` of a face, taken in the face's cyclic order,
    appears exactly once, and so does ``(v, u)``). An empty mesh passes (it bounds nothing).

    Parameters
    ----------
    faces : (m, 3) int
        Vertex indices of the triangles.

    Raises
    ------
    ValueError
        Naming the first offending face and edge: a face with a repeated vertex, a directed edge
        used twice (inconsistent orientation or a non-manifold edge), or an edge without its
        opposite (a boundary: the mesh is open).

    Examples
    --------
    >>> import trimesh
    >>> check_closed(trimesh.creation.box().faces)
    >>> check_closed(trimesh.creation.box().faces[1:])
    Traceback (most recent call last):
    ...
    ValueError: faces: edge (2, 3) of face 0 has no opposite edge (3, 2): the mesh is open ...
    """
    f = _indices(faces, "faces", 3, None)
    if not len(f):
        return
    repeated = (f[:, 0] == f[:, 1]) | (f[:, 1] == f[:, 2]) | (f[:, 2] == f[:, 0])
    if repeated.any():
        i = int(np.flatnonzero(repeated)[0])
        raise ValueError(
            f"faces[{i}] = {f[i].tolist()} repeats a vertex: a closed, consistently oriented mesh "
            "has three distinct vertices per face"
        )
    u, v = f.reshape(-1), f[:, [1, 2, 0]].reshape(-1)
    n = int(f.max()) + 1
    key = u * n + v
    order = np.argsort(key, kind="stable")
    sorted_key = key[order]
    twice = np.flatnonzero(sorted_key[1:] == sorted_key[:-1])
    if len(twice):
        k = twice[0]
        e = order[k]
        raise ValueError(
            f"faces: directed edge ({u[e]}, {v[e]}) is used by faces {order[k] // 3} and "
            f"{order[k + 1] // 3}: in a closed, consistently oriented mesh every edge is used "
            "once in each direction (the faces are inconsistently oriented or the edge is "
            "non-manifold)"
        )
    opposite = v * n + u
    at = np.minimum(np.searchsorted(sorted_key, opposite), len(sorted_key) - 1)
    missing = np.flatnonzero(sorted_key[at] != opposite)
    if len(missing):
        e = missing[0]
        raise ValueError(
            f"faces: edge ({u[e]}, {v[e]}) of face {e // 3} has no opposite edge ({v[e]}, {u[e]}):"
            " the mesh is open (a boundary edge); closed and consistently oriented meshes use "
            "every edge once in each direction"
        )


def surface_edges(faces) -> np.ndarray:
    """The undirected edges of a triangle mesh, each once, as sorted pairs.

    Parameters
    ----------
    faces : (m, 3) int
        Vertex indices of the triangles.

    Returns
    -------
    (k, 2) int64
        Rows ``(u, v)`` with ``u < v``, sorted.

    Examples
    --------
    >>> surface_edges([[0, 1, 2], [0, 2, 3]]).tolist()
    [[0, 1], [0, 2], [0, 3], [1, 2], [2, 3]]
    """
    f = _indices(faces, "faces", 3, None)
    if not len(f):
        return np.zeros((0, 2), dtype=np.int64)
    u, v = f.reshape(-1), f[:, [1, 2, 0]].reshape(-1)
    n = int(f.max()) + 1
    key = np.unique(np.minimum(u, v) * n + np.maximum(u, v))
    return np.stack([key // n, key % n], axis=1)


def _mesh(vertices, faces) -> tuple[np.ndarray, np.ndarray]:
    V = _coordinates(vertices, "vertices")
    return V, _indices(faces, "faces", 3, len(V))


# --- inside -------------------------------------------------------------------------------------


def winding_number(points, vertices, faces) -> np.ndarray:
    """The exact winding number of points with respect to a closed triangle mesh.

    The signed count of crossings of the ray from each point in the +z direction (+1 where the
    ray leaves through a face, -1 where it enters): 1 inside and 0 outside an outward-oriented
    simple closed mesh, the number of layers around the point for a self-overlapping one. Points
    outside the mesh's bounding box get 0 at once; the others meet only the faces whose
    bounding boxes contain them in x and y (a uniform grid) and reach their height. Degenerate
    cases follow the module's rule: a point is classified as ``p + (e, e**2, e**3)`` for an
    infinitesimal ``e > 0``, so the result is always the winding number of one point.

    Parameters
    ----------
    points : (n, 3) float
        Query points.
    vertices : (v, 3) float
        Mesh vertices.
    faces : (m, 3) int
        Triangles, closed and consistently oriented (checked by :func:`check_closed`).

    Returns
    -------
    (n,) int64
        Winding numbers.

    Examples
    --------
    >>> import trimesh
    >>> box = trimesh.creation.box()
    >>> winding_number([[0, 0, 0], [0, 0, 2], [0.5, 0, 0], [-0.5, 0, 0]], box.vertices,
    ...                box.faces).tolist()
    [1, 0, 0, 1]
    """
    P = _coordinates(points, "points")
    V, F = _mesh(vertices, faces)
    check_closed(F)
    winding = np.zeros(len(P), dtype=np.int64)
    if not len(F) or not len(P):
        return winding
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    # faces whose projection on the xy plane has zero area never contain the displaced point
    up = _orient2d(a[:, :2], b[:, :2], c[:, :2])
    flat = up != 0
    a, b, c, up = a[flat], b[flat], c[flat], up[flat]
    if not len(a):
        return winding
    lo = np.minimum(np.minimum(a, b), c)
    hi = np.maximum(np.maximum(a, b), c)
    near = np.flatnonzero(np.all((P >= lo.min(axis=0)) & (P <= hi.max(axis=0)), axis=1))
    q = P[near]
    pi, ti = _box_pairs(q[:, :2], q[:, :2], lo[:, :2], hi[:, :2])
    keep = hi[ti, 2] >= q[pi, 2]
    pi, ti = pi[keep], ti[keep]
    # the displaced point strictly inside the projected face: on its inner side of each edge
    for start, end in ((a, b), (b, c), (c, a)):
        s = _edge_side_2d(start[ti], end[ti], q[pi])
        keep = s == up[ti]
        pi, ti = pi[keep], ti[keep]
    # the face above the displaced point: (p - a) . n has the opposite sign of n_z
    ta, tb, tc, p = a[ti], b[ti], c[ti], q[pi]
    normal, permanent = _normals(ta, tb, tc)
    s = _side(ta, normal, permanent, p, lambda r: (ta[r], tb[r], tc[r], p[r]))
    on_plane = np.flatnonzero(s == 0)
    if len(on_plane):
        s[on_plane] = _tilt(ta[on_plane], tb[on_plane], tc[on_plane], up[ti[on_plane]])
    cross = np.flatnonzero(s != up[ti])
    counts = np.bincount(pi[cross], weights=up[ti[cross]], minlength=len(q))
    winding[near] = np.rint(counts).astype(np.int64)
    return winding


def _edge_side_2d(a: np.ndarray, b: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Sign of orient2d(a, b, p + (e, e**2)) in xy for infinitesimal e > 0; 0 only if a = b in xy.

    ``orient2d(a, b, p + (e, e**2)) = orient2d(a, b, p) + e (ay - by) + e**2 (bx - ax)``.
    """
    s = _orient2d(a[:, :2], b[:, :2], p[:, :2])
    zero = np.flatnonzero(s == 0)
    if len(zero):
        tie = _sign(a[zero, 1] - b[zero, 1])
        tie = np.where(tie == 0, _sign(b[zero, 0] - a[zero, 0]), tie)
        s[zero] = tie
    return s


def _tilt(a: np.ndarray, b: np.ndarray, c: np.ndarray, up: np.ndarray) -> np.ndarray:
    """Sign of ``(e, e**2, e**3) . n`` for n = (b - a) x (c - a), infinitesimal e > 0.

    The components of n are orient2d in the yz, zx and xy planes; ``up`` is the sign of n_z,
    nonzero for the faces this is called on.
    """
    s = _orient2d(a[:, 1:], b[:, 1:], c[:, 1:])
    zero = np.flatnonzero(s == 0)
    if len(zero):
        zx = [2, 0]
        s[zero] = _orient2d(a[zero][:, zx], b[zero][:, zx], c[zero][:, zx])
    return np.where(s == 0, up, s).astype(np.int8)


def inside(points, vertices, faces) -> np.ndarray:
    """Whether each point is inside a closed triangle mesh (exact; nonzero winding number).

    See :func:`winding_number` for the method and the module docstring for the rule on points
    exactly on the surface (they are classified as an infinitesimally displaced point; judge them
    by their :func:`distance_to_surface`, which is zero).

    Parameters
    ----------
    points : (n, 3) float
        Query points.
    vertices : (v, 3) float
        Mesh vertices.
    faces : (m, 3) int
        Triangles, closed and consistently oriented (checked by :func:`check_closed`).

    Returns
    -------
    (n,) bool
        True where the winding number is nonzero.

    Examples
    --------
    >>> import trimesh
    >>> sphere = trimesh.creation.icosphere(subdivisions=2)
    >>> inside([[0, 0, 0.9], [0, 0, 1.1]], sphere.vertices, sphere.faces).tolist()
    [True, False]
    """
    return winding_number(points, vertices, faces) != 0


# --- distance -----------------------------------------------------------------------------------


def _dot(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return x[:, 0] * y[:, 0] + x[:, 1] * y[:, 1] + x[:, 2] * y[:, 2]


def _segment_squared_distance(p: np.ndarray, a: np.ndarray, ab: np.ndarray) -> np.ndarray:
    length = _dot(ab, ab)
    t = np.clip(_dot(p - a, ab) / np.where(length > 0, length, 1.0), 0.0, 1.0)
    d = p - (a + t[:, None] * ab)
    return _dot(d, d)


def _point_triangle_squared_distance(p, a, b, c) -> np.ndarray:
    """Squared distance from points p to triangles (a, b, c), pairwise (m, 3): all regions.

    The plane's distance where the orthogonal projection falls inside the triangle, else the
    nearest of the three edges (which also covers zero-area triangles).
    """
    ab, bc, ca = b - a, c - b, a - c
    n = np.cross(ab, c - a)
    nn = _dot(n, n)
    within = nn > 0
    for start, edge in ((a, ab), (b, bc), (c, ca)):
        within &= _dot(np.cross(edge, p - start), n) >= 0
    d2 = np.minimum(
        np.minimum(_segment_squared_distance(p, a, ab), _segment_squared_distance(p, b, bc)),
        _segment_squared_distance(p, c, ca),
    )
    h = _dot(p - a, n)
    plane = h * h / np.where(within, nn, 1.0)
    return np.where(within, np.minimum(plane, d2), d2)


def distance_to_surface(points, vertices, faces) -> tuple[np.ndarray, np.ndarray]:
    """The unsigned distance from each point to a triangle mesh and the closest face.

    Exact point-triangle distances (every Voronoi region: face, edge, vertex), searched over a
    KD-tree of face centroids: the nearest few centroids' faces give an upper bound ``d0``, and
    only faces whose centroid is within ``d0 + R`` (``R`` the largest centroid-to-corner distance)
    can be closer, so those are all evaluated. The mesh need not be closed.

    Parameters
    ----------
    points : (n, 3) float
        Query points.
    vertices : (v, 3) float
        Mesh vertices.
    faces : (m, 3) int
        Triangles (at least one when there are points).

    Returns
    -------
    distance : (n,) float
        Distance to the closest point of the surface (rounding-level accuracy).
    face : (n,) int64
        A closest face (the lowest index among ties).

    Examples
    --------
    >>> import trimesh
    >>> box = trimesh.creation.box()
    >>> d, f = distance_to_surface([[0.0, 0.0, 0.1], [2.0, 2.0, 0.0]], box.vertices, box.faces)
    >>> d.round(6).tolist()
    [0.4, 2.12132]
    """
    P = _coordinates(points, "points")
    V, F = _mesh(vertices, faces)
    if not len(P):
        return np.zeros(0), np.zeros(0, dtype=np.int64)
    if not len(F):
        raise ValueError("faces is empty: the distance to an empty surface is undefined")
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    centroid = (a + b + c) / 3.0
    reach = max(float(np.sqrt(_dot(x - centroid, x - centroid)).max()) for x in (a, b, c))
    tree = cKDTree(centroid)
    k = min(_NEAREST, len(F))
    nearest = tree.query(P, k=k)[1].reshape(len(P), k)
    row = np.repeat(np.arange(len(P)), k)
    face = nearest.reshape(-1)
    bound = np.sqrt(
        _point_triangle_squared_distance(P[row], a[face], b[face], c[face]).reshape(-1, k).min(1)
    )
    radius = (bound + reach) * (1.0 + 1e-9) + 1e-300
    lists = tree.query_ball_point(P, radius, return_sorted=False)
    count = np.fromiter(map(len, lists), dtype=np.int64, count=len(P))
    face = np.fromiter(chain.from_iterable(lists), dtype=np.int64, count=int(count.sum()))
    row = np.repeat(np.arange(len(P)), count)
    d2 = _point_triangle_squared_distance(P[row], a[face], b[face], c[face])
    order = np.lexsort((face, d2, row))
    first = order[np.searchsorted(row[order], np.arange(len(P)))]
    return np.sqrt(d2[first]), face[first]


# --- crossings ----------------------------------------------------------------------------------


def edge_triangle_crossings(vertices_a, edges_a, vertices_b, faces_b) -> np.ndarray:
    """The (edge, face) pairs where a closed segment of one mesh meets a closed triangle of another.

    Exact: the segment's ends are classified against the triangle's plane and, when they are not
    strictly on one side, the segment's line against the triangle's edges, all by exact
    ``orient3d``; a segment coplanar with the triangle is tested in the three axis projections by
    exact ``orient2d`` (a coplanar overlap or contact counts as a crossing: conservative).
    Touching counts too (an end on the triangle, the segment through a vertex or an edge).
    Candidate pairs are those whose bounding boxes overlap (a uniform grid of boxes), after
    culling to the overlap of the two meshes' boxes.

    Parameters
    ----------
    vertices_a : (va, 3) float
        Vertices of the first mesh.
    edges_a : (e, 2) int
        Its segments (e.g. :func:`surface_edges`).
    vertices_b : (vb, 3) float
        Vertices of the second mesh.
    faces_b : (f, 3) int
        Its triangles (need not be closed).

    Returns
    -------
    (m, 2) int64
        Rows ``(edge index, face index)``, sorted.

    Examples
    --------
    >>> import trimesh
    >>> box = trimesh.creation.box()
    >>> edge_triangle_crossings([[0, 0, 0], [0, 0, 1], [2, 2, 2]], [[0, 1], [1, 2]],
    ...                         box.vertices, box.faces).tolist()
    [[0, 4], [1, 4]]
    """
    Va = _coordinates(vertices_a, "vertices_a")
    E = _indices(edges_a, "edges_a", 2, len(Va))
    Vb = _coordinates(vertices_b, "vertices_b")
    F = _indices(faces_b, "faces_b", 3, len(Vb))
    none = np.zeros((0, 2), dtype=np.int64)
    if not len(E) or not len(F):
        return none
    p, q = Va[E[:, 0]], Va[E[:, 1]]
    a, b, c = Vb[F[:, 0]], Vb[F[:, 1]], Vb[F[:, 2]]
    lo_e, hi_e = np.minimum(p, q), np.maximum(p, q)
    lo_t = np.minimum(np.minimum(a, b), c)
    hi_t = np.maximum(np.maximum(a, b), c)
    ek = np.flatnonzero(np.all((lo_e <= hi_t.max(0)) & (hi_e >= lo_t.min(0)), axis=1))
    if not len(ek):
        return none
    tk = np.flatnonzero(np.all((lo_t <= hi_e[ek].max(0)) & (hi_t >= lo_e[ek].min(0)), axis=1))
    i, j = _box_pairs(lo_e[ek], hi_e[ek], lo_t[tk], hi_t[tk])
    ei, ti = ek[i], tk[j]
    # the ends against the triangle's plane (triangle normals computed once per face)
    normal, permanent = _normals(a, b, c)
    sp = _side(a[ti], normal[ti], permanent[ti], p[ei],
               lambda r: (a[ti[r]], b[ti[r]], c[ti[r]], p[ei[r]]))  # fmt: skip
    sq = _side(a[ti], normal[ti], permanent[ti], q[ei],
               lambda r: (a[ti[r]], b[ti[r]], c[ti[r]], q[ei[r]]))  # fmt: skip
    keep = sp * sq <= 0
    ei, ti, coplanar = ei[keep], ti[keep], (sp[keep] == 0) & (sq[keep] == 0)
    # the segment's line against the triangle's edges
    P, Q, A, B, C = p[ei], q[ei], a[ti], b[ti], c[ti]
    u, v, w = _orient3d(P, Q, A, B), _orient3d(P, Q, B, C), _orient3d(P, Q, C, A)
    hit = ((u >= 0) & (v >= 0) & (w >= 0)) | ((u <= 0) & (v <= 0) & (w <= 0))
    hit &= ~coplanar
    flat = np.flatnonzero(coplanar & (u == 0) & (v == 0) & (w == 0))
    if len(flat):
        meet = np.ones(len(flat), dtype=bool)
        for drop in range(3):
            axes = [k for k in range(3) if k != drop]
            meet &= _segment_meets_triangle_2d(*(x[flat][:, axes] for x in (P, Q, A, B, C)))
        hit[flat] = meet
    out = np.stack([ei[hit], ti[hit]], axis=1)
    return out[np.lexsort((out[:, 1], out[:, 0]))]


def _within(sides: list[np.ndarray]) -> np.ndarray:
    """Whether a point is on the closed inner side of all three edges (all >= 0 or all <= 0)."""
    s0, s1, s2 = sides
    return ((s0 >= 0) & (s1 >= 0) & (s2 >= 0)) | ((s0 <= 0) & (s1 <= 0) & (s2 <= 0))


def _segment_meets_triangle_2d(p, q, a, b, c) -> np.ndarray:
    """Whether closed 2D segments (p, q) meet closed triangles (a, b, c), exactly; all (m, 2).

    An end inside a (nonzero-area) triangle, or the segment meeting one of its closed edges (a
    zero-area triangle is the union of its edges). Segments ``(p, q)`` and ``(r, s)`` meet when
    each one's ends are not strictly on one side of the other's line, or, all four points being
    collinear, when their x and y ranges overlap.
    """
    edges = ((a, b), (b, c), (c, a))
    side_p = [_orient2d(r, s, p) for r, s in edges]
    side_q = [_orient2d(r, s, q) for r, s in edges]
    meet = (_orient2d(a, b, c) != 0) & (_within(side_p) | _within(side_q))
    line = [_orient2d(p, q, x) for x in (a, b, c)]  # each corner against the segment's line
    low, high = np.minimum(p, q), np.maximum(p, q)
    for k, (r, s) in enumerate(edges):
        o1, o2, o3, o4 = line[k], line[(k + 1) % 3], side_p[k], side_q[k]
        collinear = (o1 == 0) & (o2 == 0) & (o3 == 0) & (o4 == 0)
        crossing = (o1 * o2 <= 0) & (o3 * o4 <= 0) & ~collinear
        overlap = np.all(
            np.maximum(low, np.minimum(r, s)) <= np.minimum(high, np.maximum(r, s)), axis=1
        )
        meet |= crossing | (collinear & overlap)
    return meet
