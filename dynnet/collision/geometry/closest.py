"""Closest points on triangles: Ericson's exact point-triangle distance, searched over a KD-tree of
centroids (or libigl's AABB tree), and its brute-force reference."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from dynnet.collision.geometry import backends
from dynnet.collision.geometry._inputs import _CHUNK_PAIRS, _mesh_args
from dynnet.errors import InputError, require

#: Relative tolerance (of the mesh's bounding-box diagonal, squared for squared distances) within
#: which the fast and the brute-force closest-point searches agree.
DISTANCE_TOLERANCE = 1e-9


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
        distance = backends._igl_point_mesh_distance()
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
