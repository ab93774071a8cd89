"""Winding numbers: the exact sum of solid angles, libigl's fast approximation, and the signed
count of a ray's crossings (exact on closed meshes)."""

from __future__ import annotations

import numpy as np

from dynnet.collision.geometry import backends
from dynnet.collision.geometry._inputs import _CHUNK_PAIRS, _compact, _mesh_args
from dynnet.errors import InputError, require

#: Largest difference between the fast and the exact winding number at points farther than one
#: triangle size from the surface (libigl's Barnes-Hut approximation at beta = 2 reaches ~6e-3 on
#: the paper's scene). Also the tolerance of the naive-vs-fast tests.
WINDING_TOLERANCE = 2e-2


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
    fast = backends._igl_fast_winding() if backend in ("auto", "igl") else None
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
