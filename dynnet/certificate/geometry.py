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
float64 and accepted when it exceeds Shewchuk's static error bound (``(3 + 16 eps) eps`` times
the permanent in 2D, ``(7 + 56 eps) eps`` times it in 3D, eps = 2**-53, plus an absolute
``1e-200`` that covers underflow); a determinant whose every product has an exactly zero
factor is zero (a float difference is zero exactly when the true one is: points on axis-aligned
faces); the few others are recomputed exactly with Python integers (a float64 is an integer
times a power of two, so scaling a batch by its smallest power of two makes the arithmetic
exact). Coordinates must be finite with magnitude at most :data:`MAX_COORDINATE`
(``1e90``: no product of three differences can overflow, and the underflow slack is valid).

Degenerate cases
----------------
* **Inside test.** A query point ``p`` is classified exactly as the point
  ``p + (e, e**2, e**3)`` for an infinitesimal ``e > 0`` (simulation of simplicity). That point
  lies on no face and its +z ray meets no edge or vertex, so a ray through an edge or a vertex,
  or a point exactly on the surface, still gives the winding number of one well-defined point:
  parity is always consistent. A point exactly inside a face is inside when the first nonzero
  component (in the order x, y, z) of that face's outward normal is negative, outside when it is
  positive; on an edge or a vertex, as its displaced point lies. The verdict on a point exactly
  on the surface therefore says little; its :func:`distance_to_surface` (zero) is what a
  certificate should judge.
* **Crossings.** The closed segment and the closed triangle are tested for any common point:
  touching (an end on the triangle, the segment through a vertex or an edge) counts, and a
  segment coplanar with a triangle counts when the two overlap or touch in their plane
  (conservative: a coplanar contact is reported as a crossing). Zero-area triangles are the
  union of their edges; zero-length segments are points.
* **Distance.** Floating-point (not exact) evaluation of the exact formula: the distance to the
  plane when the orthogonal projection falls inside the triangle, else to the nearest edge. A
  point exactly on the surface gets a distance at rounding level.

Examples
--------
>>> import trimesh
>>> box = trimesh.creation.box()
>>> inside([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]], box.vertices, box.faces).tolist()
[True, False]
"""

from __future__ import annotations

from itertools import chain

import numpy as np
from numpy.typing import ArrayLike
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

#: Largest accepted magnitude of a coordinate: products of three coordinate differences stay
#: finite, and the floating-point filters' underflow slack holds.
MAX_COORDINATE = 1e90

_EPS = 2.0**-53
_ERR2 = (3.0 + 16.0 * _EPS) * _EPS  # Shewchuk's ccwerrboundA
_ERR3 = (7.0 + 56.0 * _EPS) * _EPS  # Shewchuk's o3derrboundA
_UNDERFLOW = 1e-200  # bounds the error of underflowed products when |coordinates| <= 1e90
_NEAREST = 4  # faces of the nearest centroids that give a distance's first upper bound
_CELL = 2.0  # grid cell size in mean box sides (measured on the benchmark: 1.5 to 3 within 5 %)
_MAX_ENTRIES = 16  # grid cells per box, on average, beyond which the cells are made larger
_MAX_CELLS_PER_AXIS = 1 << 20

# Arrays of coordinates are stored as rows, (3, n) or (2, n): numpy's reductions over a short
# trailing axis and its 2D fancy indexing are several times slower than the same work on rows.


# --- input checks -------------------------------------------------------------------------------


def _coordinates(value, name: str) -> np.ndarray:
    """(n, 3) floats -> (3, n) contiguous rows, checked finite and at most MAX_COORDINATE."""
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
    return np.ascontiguousarray(array.T)


def _indices(value, name: str, width: int, n_vertices: int | None) -> np.ndarray:
    """(m, width) vertex indices -> (width, m) contiguous int64 rows, checked in range."""
    array = np.asarray(value)
    if array.size == 0:
        array = array.reshape(0, width)
    if array.ndim != 2 or array.shape[1] != width:
        raise ValueError(f"{name} must have shape (m, {width}), got shape {array.shape}")
    if not (np.issubdtype(array.dtype, np.integer) or array.size == 0):
        raise ValueError(f"{name} must hold integer vertex indices, got dtype {array.dtype}")
    array = array.astype(np.int64)
    limit = np.iinfo(np.int32).max if n_vertices is None else n_vertices
    if array.size and (array.min() < 0 or array.max() >= limit):
        row = int(np.flatnonzero(((array < 0) | (array >= limit)).any(axis=1))[0])
        raise ValueError(
            f"{name}[{row}] = {array[row].tolist()}: vertex indices must be in [0, {limit})"
        )
    return np.ascontiguousarray(array.T)


def _mesh(vertices, faces, name: str = "") -> tuple[np.ndarray, np.ndarray]:
    V = _coordinates(vertices, "vertices" + name)
    return V, _indices(faces, "faces" + name, 3, V.shape[1])


def _corners(V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The three corners of every face, each (3, m)."""
    return tuple(V.take(F[k], axis=1) for k in range(3))


# --- exact predicates ---------------------------------------------------------------------------


def _sign(x: np.ndarray) -> np.ndarray:
    """Sign as int8 in {-1, 0, 1} (float or object arrays)."""
    return (x > 0).astype(np.int8) - (x < 0).astype(np.int8)


def _exact_integers(x: np.ndarray) -> np.ndarray:
    """Float array -> object array of Python ints equal to ``x * 2**k`` for one integer k."""
    mantissa, exponent = np.frexp(x)
    m = (mantissa * 2.0**53).astype(np.int64)  # exact: |mantissa| in [0.5, 1)
    nonzero = m != 0
    e = exponent.astype(np.int64)
    shift = np.where(nonzero, e - (e[nonzero].min() if nonzero.any() else 0), 0)
    return np.left_shift(m.astype(object), shift.astype(object))


def _exact_orient2d(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Exact sign of ``(bx - ax)(cy - ay) - (by - ay)(cx - ax)``; a, b, c: (2, m)."""
    A, B, C = _exact_integers(np.stack([a, b, c]))
    return _sign((B[0] - A[0]) * (C[1] - A[1]) - (B[1] - A[1]) * (C[0] - A[0]))


def _exact_orient3d(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Exact sign of ``(d - a) . ((b - a) x (c - a))``; a, b, c, d: (3, m)."""
    A, B, C, D = _exact_integers(np.stack([a, b, c, d]))
    u, v, w = B - A, C - A, D - A
    return _sign(
        w[0] * (u[1] * v[2] - u[2] * v[1])
        + w[1] * (u[2] * v[0] - u[0] * v[2])
        + w[2] * (u[0] * v[1] - u[1] * v[0])
    )


def _orient2d(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Exact sign of ``(bx - ax)(cy - ay) - (by - ay)(cx - ax)`` (counter-clockwise > 0).

    a, b, c : (2, m) float rows. Returns (m,) int8 in {-1, 0, 1}.
    """
    ux, uy, vx, vy = b[0] - a[0], b[1] - a[1], c[0] - a[0], c[1] - a[1]
    left, right = ux * vy, uy * vx
    det = left - right
    sign = _sign(det)
    unsure = np.flatnonzero(np.abs(det) <= _ERR2 * (np.abs(left) + np.abs(right)) + _UNDERFLOW)
    if len(unsure):
        # a float difference is zero exactly when the true one is: such products are exactly 0
        zero = ((ux[unsure] == 0) | (vy[unsure] == 0)) & ((uy[unsure] == 0) | (vx[unsure] == 0))
        sign[unsure[zero]] = 0
        rest = unsure[~zero]
        if len(rest):
            sign[rest] = _exact_orient2d(a[:, rest], b[:, rest], c[:, rest])
    return sign


def _normals(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Float ``(b - a) x (c - a)`` and its permanent (|products| summed per component), (3, m)."""
    u, v = b - a, c - a
    products = (
        (u[1] * v[2], u[2] * v[1]),
        (u[2] * v[0], u[0] * v[2]),
        (u[0] * v[1], u[1] * v[0]),
    )
    normal = np.stack([x - y for x, y in products])
    permanent = np.stack([np.abs(x) + np.abs(y) for x, y in products])
    return normal, permanent


def _side(a, normal, permanent, d, corners) -> np.ndarray:
    """Exact sign of ``(d - a) . normal`` where ``normal, permanent = _normals(a, b, c)``.

    The float evaluation has the structure of Shewchuk's orient3d (a row of differences times
    the 2x2 minors of two other rows), so his bound applies. ``corners(rows) -> (a, b, c, d)``
    gives the float corners of the rows within the bound: those whose every term has an exactly
    zero factor are zero (points on an axis-aligned face), the others are computed exactly.
    """
    w = d - a
    det = w[0] * normal[0] + w[1] * normal[1] + w[2] * normal[2]
    np.abs(w, out=w)
    bound = w[0] * permanent[0] + w[1] * permanent[1] + w[2] * permanent[2]
    sign = _sign(det)
    unsure = np.flatnonzero(np.abs(det) <= _ERR3 * bound + _UNDERFLOW)
    if len(unsure):
        a, b, c, d = corners(unsure)
        u, v, w = b - a, c - a, d - a  # zero exactly when the true differences are
        zero = np.ones(len(unsure), dtype=bool)
        for i, j, k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
            minor = ((u[j] == 0) | (v[k] == 0)) & ((u[k] == 0) | (v[j] == 0))
            zero &= (w[i] == 0) | minor
        sign[unsure[zero]] = 0
        rest = np.flatnonzero(~zero)
        if len(rest):
            sign[unsure[rest]] = _exact_orient3d(a[:, rest], b[:, rest], c[:, rest], d[:, rest])
    return sign


def _orient3d(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Exact sign of ``(d - a) . ((b - a) x (c - a))``; a, b, c, d: (3, m). Returns (m,) int8."""
    normal, permanent = _normals(a, b, c)
    return _side(a, normal, permanent, d, lambda r: (a[:, r], b[:, r], c[:, r], d[:, r]))


# --- broad phase --------------------------------------------------------------------------------


def _cell_of(x: np.ndarray, origin: float, inverse: float, dim: int) -> np.ndarray:
    """Cell coordinates along one axis: monotone in x, so a box's cells contain its points'."""
    return np.clip(np.floor((x - origin) * inverse), 0, dim - 1).astype(np.int64)


def _cell_ranges(lo, hi, origin, inverse, dims):
    """First cell and number of cells per axis of boxes (lo, hi), (d, k), and their product."""
    first = [_cell_of(lo[k], origin[k], inverse, dims[k]) for k in range(len(lo))]
    count = [_cell_of(hi[k], origin[k], inverse, dims[k]) - first[k] + 1 for k in range(len(lo))]
    total = count[0]
    for c in count[1:]:
        total = total * c
    return first, count, total


def _cell_entries(first, count, total, dims) -> tuple[np.ndarray, np.ndarray]:
    """(box index, cell key) for every grid cell each box overlaps (from _cell_ranges)."""
    box = np.repeat(np.arange(len(total)), total)
    local = np.arange(len(box)) - np.repeat(np.cumsum(total) - total, total)
    key = np.zeros(len(box), dtype=np.int64)
    stride = 1
    for k in range(len(first)):
        local, offset = np.divmod(local, count[k].take(box))
        key += (first[k].take(box) + offset) * stride
        stride *= int(dims[k])
    return box, key


def _box_pairs(lo1, hi1, lo2, hi2) -> tuple[np.ndarray, np.ndarray]:
    """All (i, j) with closed box i of set 1 overlapping closed box j of set 2, each pair once.

    Boxes are (d, k) rows of lower and upper corners (d = 2 or 3). A uniform grid: every box is
    entered in the cells it overlaps, boxes of the two sets meet in common cells, and a pair is
    kept only in the cell of the lower corner of the two boxes' intersection (which both boxes
    overlap, the cell index being monotone), so no pair is reported twice. The cell is
    ``_CELL`` times the larger of the two sets' mean box sides, doubled while the boxes would
    fill more than ``_MAX_ENTRIES`` cells each on average (a few huge boxes among small ones).
    """
    empty = np.zeros(0, dtype=np.int64)
    if not lo1.shape[1] or not lo2.shape[1]:
        return empty, empty
    d = len(lo1)
    origin = np.minimum(lo1.min(axis=1), lo2.min(axis=1))
    span = np.maximum(hi1.max(axis=1), hi2.max(axis=1)) - origin
    side = max(float((hi1 - lo1).mean()), float((hi2 - lo2).mean()))
    size = max(_CELL * side, float(span.max()) / _MAX_CELLS_PER_AXIS, np.finfo(float).tiny)
    while True:
        inverse = 1.0 / size
        dims = np.minimum(np.floor(span * inverse).astype(np.int64) + 1, _MAX_CELLS_PER_AXIS)
        ranges1 = _cell_ranges(lo1, hi1, origin, inverse, dims)
        ranges2 = _cell_ranges(lo2, hi2, origin, inverse, dims)
        entries = int(ranges1[2].sum()) + int(ranges2[2].sum())
        if entries <= _MAX_ENTRIES * (lo1.shape[1] + lo2.shape[1]):
            break
        size *= 2.0
    box1, key1 = _cell_entries(*ranges1, dims)
    box2, key2 = _cell_entries(*ranges2, dims)
    # numpy sorts 16-bit integers by radix, several times faster than int64
    order = np.argsort(key2.astype(np.uint16) if dims.prod() <= 1 << 16 else key2, kind="stable")
    key2, box2 = key2.take(order), box2.take(order)
    start = np.searchsorted(key2, key1, side="left")
    count = np.searchsorted(key2, key1, side="right") - start
    n = int(count.sum())
    if not n:
        return empty, empty
    i = np.repeat(box1, count)
    j = box2.take(np.repeat(start - np.cumsum(count) + count, count) + np.arange(n))
    key = np.repeat(key1, count)
    keep = np.ones(n, dtype=bool)
    stride = 1
    for k in range(d):
        lower = np.maximum(lo1[k].take(i), lo2[k].take(j))
        keep &= lower <= np.minimum(hi1[k].take(i), hi2[k].take(j))
        key -= _cell_of(lower, origin[k], inverse, dims[k]) * stride
        stride *= int(dims[k])
    keep &= key == 0
    return i[keep], j[keep]


# --- meshes -------------------------------------------------------------------------------------


def check_closed(faces: ArrayLike) -> None:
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
    ValueError: faces: edge (...) of face ... has no opposite edge (...): the mesh is open ...
    """
    f = _indices(faces, "faces", 3, None)
    if not f.shape[1]:
        return
    repeated = (f[0] == f[1]) | (f[1] == f[2]) | (f[2] == f[0])
    if repeated.any():
        i = int(np.flatnonzero(repeated)[0])
        raise ValueError(
            f"faces[{i}] = {f[:, i].tolist()} repeats a vertex: a closed, consistently oriented "
            "mesh has three distinct vertices per face"
        )
    # edge 3 i + k of face i starts at its corner k; key: (undirected edge, direction) in one int
    u, v = f.T.reshape(-1), f[[1, 2, 0]].T.reshape(-1)
    n = int(f.max()) + 1
    key = (np.minimum(u, v) * n + np.maximum(u, v)) * 2 + (u < v)
    ordered = np.sort(key)
    twice = np.flatnonzero(ordered[1:] == ordered[:-1])
    if len(twice):
        e = np.flatnonzero(key == ordered[twice[0]])
        raise ValueError(
            f"faces: directed edge ({u[e[0]]}, {v[e[0]]}) is used by faces {e[0] // 3} and "
            f"{e[1] // 3}: in a closed, consistently oriented mesh every edge is used once in "
            "each direction (the faces are inconsistently oriented or the edge is non-manifold)"
        )
    # no directed edge twice: closed iff the sorted keys come in pairs (edge, 0), (edge, 1)
    even, odd = ordered[0::2], ordered[1::2]
    unpaired = np.flatnonzero(even[: len(odd)] + 1 != odd)
    if len(unpaired) or len(even) > len(odd):
        k = 2 * int(unpaired[0]) if len(unpaired) else len(ordered) - 1
        e = int(np.flatnonzero(key == ordered[k])[0])
        raise ValueError(
            f"faces: edge ({u[e]}, {v[e]}) of face {e // 3} has no opposite edge ({v[e]}, {u[e]}):"
            " the mesh is open (a boundary edge); closed and consistently oriented meshes use "
            "every edge once in each direction"
        )


def surface_edges(faces: ArrayLike) -> np.ndarray:
    """The undirected edges of a triangle mesh, each once, as sorted pairs.

    Parameters
    ----------
    faces : (m, 3) int
        Vertex indices of the triangles.

    Returns
    -------
    (k, 2) int64
        Rows ``(u, v)`` with ``u < v``, in increasing order.

    Examples
    --------
    >>> surface_edges([[0, 1, 2], [0, 2, 3]]).tolist()
    [[0, 1], [0, 2], [0, 3], [1, 2], [2, 3]]
    """
    f = _indices(faces, "faces", 3, None)
    if not f.shape[1]:
        return np.zeros((0, 2), dtype=np.int64)
    u, v = f.reshape(-1), f[[1, 2, 0]].reshape(-1)
    n = int(f.max()) + 1
    key = np.sort(np.minimum(u, v) * n + np.maximum(u, v))
    key = key[np.concatenate([[True], key[1:] != key[:-1]])]
    return np.stack([key // n, key % n], axis=1)


# --- inside -------------------------------------------------------------------------------------


def winding_number(points: ArrayLike, vertices: ArrayLike, faces: ArrayLike) -> np.ndarray:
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
    check_closed(F.T)
    winding = np.zeros(P.shape[1], dtype=np.int64)
    if not F.shape[1] or not P.shape[1]:
        return winding
    a, b, c = _corners(V, F)
    lo, hi = np.minimum(np.minimum(a, b), c), np.maximum(np.maximum(a, b), c)
    near = np.flatnonzero(_in_range(P, P, lo.min(axis=1), hi.max(axis=1)))
    if not len(near):
        return winding
    q = P.take(near, axis=1)
    # the faces that can be above a near point: meeting the points' xy range, up to their height
    low, high = q.min(axis=1), q.max(axis=1)
    high[2] = np.inf
    faces = np.flatnonzero(_in_range(lo, hi, low, high))
    a, b, c, lo, hi = (x.take(faces, axis=1) for x in (a, b, c, lo, hi))
    # faces whose projection on the xy plane has zero area never contain the displaced point
    up = _orient2d(a[:2], b[:2], c[:2])
    flat = np.flatnonzero(up)
    a, b, c, lo, hi, up = (x.take(flat, axis=-1) for x in (a, b, c, lo, hi, up))
    pi, ti = _box_pairs(q[:2], q[:2], lo[:2], hi[:2])
    keep = hi[2].take(ti) >= q[2].take(pi)  # the face reaches the point's height
    pi, ti = pi[keep], ti[keep]
    # the displaced point strictly inside the projected face: on its inner side of each edge
    for start, end in ((a, b), (b, c), (c, a)):
        s = _edge_side_2d(
            start[:2].take(ti, axis=1), end[:2].take(ti, axis=1), q[:2].take(pi, axis=1)
        )
        keep = s == up.take(ti)
        pi, ti = pi[keep], ti[keep]
    # the face above the displaced point: (p - a) . n has the sign opposite to n_z
    ta, tb, tc, p = a.take(ti, axis=1), b.take(ti, axis=1), c.take(ti, axis=1), q.take(pi, axis=1)
    up = up.take(ti)
    s = _orient3d(ta, tb, tc, p)
    on_plane = np.flatnonzero(s == 0)
    if len(on_plane):
        s[on_plane] = _tilt(ta[:, on_plane], tb[:, on_plane], tc[:, on_plane], up[on_plane])
    cross = np.flatnonzero(s != up)
    counts = np.bincount(pi[cross], weights=up[cross], minlength=len(near))
    winding[near] = np.rint(counts).astype(np.int64)
    return winding


def _edge_side_2d(a: np.ndarray, b: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Sign of orient2d(a, b, p + (e, e**2)) for infinitesimal e > 0; (2, m) rows.

    ``orient2d(a, b, p + (e, e**2)) = orient2d(a, b, p) + e (ay - by) + e**2 (bx - ax)``, so it
    is zero only when a = b.
    """
    s = _orient2d(a, b, p)
    zero = np.flatnonzero(s == 0)
    if len(zero):
        tie = _sign(a[1, zero] - b[1, zero])
        s[zero] = np.where(tie == 0, _sign(b[0, zero] - a[0, zero]), tie)
    return s


def _tilt(a: np.ndarray, b: np.ndarray, c: np.ndarray, up: np.ndarray) -> np.ndarray:
    """Sign of ``(e, e**2, e**3) . n`` for n = (b - a) x (c - a), infinitesimal e > 0.

    The components of n are orient2d in the yz, zx and xy planes; ``up`` is the sign of n_z,
    nonzero for the faces this is called on.
    """
    s = _orient2d(a[1:], b[1:], c[1:])
    zero = np.flatnonzero(s == 0)
    if len(zero):
        zx = [2, 0]
        s[zero] = _orient2d(a[zx][:, zero], b[zx][:, zero], c[zx][:, zero])
    return np.where(s == 0, up, s).astype(np.int8)


def inside(points: ArrayLike, vertices: ArrayLike, faces: ArrayLike) -> np.ndarray:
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
    return x[0] * y[0] + x[1] * y[1] + x[2] * y[2]


def _cross(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return np.stack(
        [x[1] * y[2] - x[2] * y[1], x[2] * y[0] - x[0] * y[2], x[0] * y[1] - x[1] * y[0]]
    )


def _segment_squared_distance(p: np.ndarray, a: np.ndarray, ab: np.ndarray) -> np.ndarray:
    length = _dot(ab, ab)
    t = np.clip(_dot(p - a, ab) / np.where(length > 0, length, 1.0), 0.0, 1.0)
    d = p - (a + t * ab)
    return _dot(d, d)


def _point_triangle_squared_distance(p, a, b, c) -> np.ndarray:
    """Squared distance from points p to triangles (a, b, c), pairwise, (3, m) rows.

    The plane's distance where the orthogonal projection falls inside the triangle, else the
    nearest of the three edges (which also covers zero-area triangles): every Voronoi region.
    """
    ab, bc, ca = b - a, c - b, a - c
    n = _cross(ab, c - a)
    nn = _dot(n, n)
    within = nn > 0
    for start, edge in ((a, ab), (b, bc), (c, ca)):
        within &= _dot(_cross(edge, p - start), n) >= 0
    d2 = np.minimum(
        np.minimum(_segment_squared_distance(p, a, ab), _segment_squared_distance(p, b, bc)),
        _segment_squared_distance(p, c, ca),
    )
    h = _dot(p - a, n)
    return np.where(within, np.minimum(h * h / np.where(within, nn, 1.0), d2), d2)


def distance_to_surface(
    points: ArrayLike, vertices: ArrayLike, faces: ArrayLike
) -> tuple[np.ndarray, np.ndarray]:
    """The unsigned distance from each point to a triangle mesh and the closest face.

    Exact point-triangle distances (every Voronoi region: face, edge, vertex). Only the faces near
    the points' bounding box are searched (grown by one mean face size, then, if some point is
    farther than that, by the largest distance found), over a KD-tree of their centroids: the
    faces of the nearest few centroids give an upper bound ``d0`` per point, and only faces whose
    centroid is within ``d0 + R`` (``R`` the largest centroid-to-corner distance) can be closer, so
    those are all evaluated. The mesh need not be closed.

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
    n = P.shape[1]
    if not n:
        return np.zeros(0), np.zeros(0, dtype=np.int64)
    if not F.shape[1]:
        raise ValueError("faces is empty: the distance to an empty surface is undefined")
    a, b, c = _corners(V, F)
    lo, hi = np.minimum(np.minimum(a, b), c), np.maximum(np.maximum(a, b), c)
    low, high = P.min(axis=1), P.max(axis=1)
    # a face whose box misses the points' box grown by m is farther than m from every point
    margin = float((hi - lo).mean())
    near = np.flatnonzero(_in_range(lo, hi, low - margin, high + margin))
    if len(near):
        distance, face = _nearest_faces(P, a, b, c, near)
        reach = float(distance.max()) * (1.0 + 1e-9)
        if reach <= margin:
            return distance, face
        near = np.flatnonzero(_in_range(lo, hi, low - reach, high + reach))
    else:
        near = np.arange(F.shape[1])
    return _nearest_faces(P, a, b, c, near)


def _nearest_faces(P, a, b, c, faces) -> tuple[np.ndarray, np.ndarray]:
    """Distance from points P to the nearest of the given faces, and which (lowest index of ties).

    The faces of the nearest few centroids give an upper bound ``d0`` per point; only faces whose
    centroid is within ``d0 + R`` (``R`` the largest centroid-to-corner distance) can be closer.
    """
    a, b, c = (x.take(faces, axis=1) for x in (a, b, c))
    n = P.shape[1]
    centroid = (a + b + c) / 3.0
    reach = max(float(_dot(x - centroid, x - centroid).max()) for x in (a, b, c)) ** 0.5
    tree = cKDTree(centroid.T)
    k = min(_NEAREST, len(faces))
    face = tree.query(P.T, k=k)[1].reshape(-1)
    d2 = _point_triangle_squared_distance(
        np.repeat(P, k, axis=1), *(x.take(face, axis=1) for x in (a, b, c))
    )
    radius = (np.sqrt(d2.reshape(n, k).min(axis=1)) + reach) * (1.0 + 1e-9) + 1e-300
    lists = tree.query_ball_point(P.T, radius, return_sorted=False)
    count = np.fromiter(map(len, lists), dtype=np.int64, count=n)
    face = np.fromiter(chain.from_iterable(lists), dtype=np.int64, count=int(count.sum()))
    row = np.repeat(np.arange(n), count)
    d2 = _point_triangle_squared_distance(
        P.take(row, axis=1), *(x.take(face, axis=1) for x in (a, b, c))
    )
    order = np.lexsort((face, d2, row))
    first = order[np.searchsorted(row[order], np.arange(n))]
    return np.sqrt(d2[first]), faces[face[first]]


# --- crossings ----------------------------------------------------------------------------------


def edge_triangle_crossings(
    vertices_a: ArrayLike, edges_a: ArrayLike, vertices_b: ArrayLike, faces_b: ArrayLike
) -> np.ndarray:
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
        Rows ``(edge index, face index)``, in increasing order.

    Examples
    --------
    The segment from the centre of a unit box up through its top face (whose diagonal it meets,
    so both top triangles count), and one that misses the box:

    >>> import trimesh
    >>> box = trimesh.creation.box()
    >>> edge_triangle_crossings([[0, 0, 0], [0, 0, 1], [2, 2, 2]], [[0, 1], [1, 2]],
    ...                         box.vertices, box.faces).tolist()
    [[0, 4], [0, 6]]
    """
    Va = _coordinates(vertices_a, "vertices_a")
    E = _indices(edges_a, "edges_a", 2, Va.shape[1])
    Vb, F = _mesh(vertices_b, faces_b, "_b")
    none = np.zeros((0, 2), dtype=np.int64)
    if not E.shape[1] or not F.shape[1]:
        return none
    p, q = Va.take(E[0], axis=1), Va.take(E[1], axis=1)
    a, b, c = _corners(Vb, F)
    lo_e, hi_e = np.minimum(p, q), np.maximum(p, q)
    lo_t, hi_t = np.minimum(np.minimum(a, b), c), np.maximum(np.maximum(a, b), c)
    ek = np.flatnonzero(_in_range(lo_e, hi_e, lo_t.min(axis=1), hi_t.max(axis=1)))
    if not len(ek):
        return none
    lo_e, hi_e = lo_e.take(ek, axis=1), hi_e.take(ek, axis=1)
    tk = np.flatnonzero(_in_range(lo_t, hi_t, lo_e.min(axis=1), hi_e.max(axis=1)))
    i, j = _box_pairs(lo_e, hi_e, lo_t.take(tk, axis=1), hi_t.take(tk, axis=1))
    ei, ti = ek[i], tk[j]
    # the ends against the triangle's plane
    P, Q, A, B, C = (x.take(r, axis=1) for x, r in ((p, ei), (q, ei), (a, ti), (b, ti), (c, ti)))
    normal, permanent = _normals(A, B, C)
    sp = _side(A, normal, permanent, P, lambda r: (A[:, r], B[:, r], C[:, r], P[:, r]))
    sq = _side(A, normal, permanent, Q, lambda r: (A[:, r], B[:, r], C[:, r], Q[:, r]))
    keep = np.flatnonzero(sp * sq <= 0)
    ei, ti, coplanar = ei[keep], ti[keep], (sp[keep] == 0) & (sq[keep] == 0)
    P, Q, A, B, C = (x.take(keep, axis=1) for x in (P, Q, A, B, C))
    # the segment's line against the triangle's edges
    u, v, w = _orient3d(P, Q, A, B), _orient3d(P, Q, B, C), _orient3d(P, Q, C, A)
    hit = ((u >= 0) & (v >= 0) & (w >= 0)) | ((u <= 0) & (v <= 0) & (w <= 0))
    hit &= ~coplanar
    flat = np.flatnonzero(coplanar & (u == 0) & (v == 0) & (w == 0))
    if len(flat):
        meet = np.ones(len(flat), dtype=bool)
        for axes in ([1, 2], [2, 0], [0, 1]):
            meet &= _segment_meets_triangle_2d(*(x[axes][:, flat] for x in (P, Q, A, B, C)))
        hit[flat] = meet
    out = np.stack([ei[hit], ti[hit]], axis=1)
    return out[np.lexsort((out[:, 1], out[:, 0]))]


def _in_range(lo: np.ndarray, hi: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Whether boxes (lo, hi), (3, k) rows, overlap the closed box [low, high]."""
    return (
        (lo[0] <= high[0])
        & (hi[0] >= low[0])
        & (lo[1] <= high[1])
        & (hi[1] >= low[1])
        & (lo[2] <= high[2])
        & (hi[2] >= low[2])
    )


def _within(sides: list[np.ndarray]) -> np.ndarray:
    """Whether a point is on the closed inner side of all three edges (all >= 0 or all <= 0)."""
    s0, s1, s2 = sides
    return ((s0 >= 0) & (s1 >= 0) & (s2 >= 0)) | ((s0 <= 0) & (s1 <= 0) & (s2 <= 0))


def _segment_meets_triangle_2d(p, q, a, b, c) -> np.ndarray:
    """Whether closed 2D segments (p, q) meet closed triangles (a, b, c), exactly; (2, m) rows.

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
        overlap = np.maximum(low, np.minimum(r, s)) <= np.minimum(high, np.maximum(r, s))
        meet |= crossing | (collinear & overlap[0] & overlap[1])
    return meet
