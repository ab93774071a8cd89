"""The closest points on the other surface's triangles (section 2.2's corresponding
points): exact point-triangle distances over candidate triangles, ties broken
within :data:`TIE_TOLERANCE`, and the brute-force reference."""

from __future__ import annotations

import numpy as np

__all__ = ["TIE_TOLERANCE"]


#: Two triangles tie when their distances to a vertex differ by less than this, relative to the
#: distance plus the vertex's largest coordinate (far above rounding, far below any real gap).
TIE_TOLERANCE = 1e-9


#: Point-triangle pairs measured at once by the reference (bounds memory).
_CHUNK_PAIRS = 1 << 17


def _norm2(x: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", x, x)


def _cross(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    out = np.empty_like(x)
    out[:, 0] = x[:, 1] * y[:, 2] - x[:, 2] * y[:, 1]
    out[:, 1] = x[:, 2] * y[:, 0] - x[:, 0] * y[:, 2]
    out[:, 2] = x[:, 0] * y[:, 1] - x[:, 1] * y[:, 0]
    return out


def _closest_points(p, a, b, c, barycentric: bool = False):
    """Squared distances of the points to the triangles ``abc``, row by row (and barycentrics).

    The projection on the triangle's plane when it falls inside the triangle, else the nearest
    point of its three edges (first of ``ab``, ``ac``, ``bc`` on ties); triangles with ``sin`` of
    the angle at ``a`` below ``1e-5`` count by their edges (the sliver rule of
    :func:`~dynnet.collision.geometry.point_triangle_closest`, which this matches within
    rounding with a third of its numpy operations). Returns ``d2`` or ``(d2, barycentric)``.
    """
    ab, ac, ap = b - a, c - a, p - a
    d00, d01, d11 = _norm2(ab), np.einsum("ij,ij->i", ab, ac), _norm2(ac)
    d20, d21 = np.einsum("ij,ij->i", ap, ab), np.einsum("ij,ij->i", ap, ac)
    denom = _norm2(_cross(ab, ac))  # = d00 d11 - d01^2, without its cancellation on slivers
    ok = denom > 1e-10 * d00 * d11
    inv = 1.0 / np.where(ok, denom, 1.0)
    v = (d11 * d20 - d01 * d21) * inv
    w = (d00 * d21 - d01 * d20) * inv
    inside = ok & (v >= 0) & (w >= 0) & (v + w <= 1)
    diff = ap - v[:, None] * ab - w[:, None] * ac
    face = np.where(inside, _norm2(diff), np.inf)
    start, edge = np.stack([a, a, b]), np.stack([ab, ac, c - b])
    rel = p[None] - start
    length2 = np.einsum("kij,kij->ki", edge, edge)
    along = np.einsum("kij,kij->ki", rel, edge) / np.where(length2 > 0, length2, 1.0)
    np.clip(along, 0.0, 1.0, out=along)
    rel -= along[..., None] * edge
    to_edge = np.einsum("kij,kij->ki", rel, rel)
    nearest = to_edge.argmin(axis=0)
    d2 = np.where(inside, face, to_edge[nearest, np.arange(p.shape[0])])
    if not barycentric:
        return d2
    t = along[nearest, np.arange(p.shape[0])]
    # edges ab, ac, bc (nearest 0, 1, 2): weights (1 - t, t, 0), (1 - t, 0, t), (0, 1 - t, t)
    bary = np.empty((p.shape[0], 3))
    bary[:, 0] = np.where(inside, 1.0 - v - w, np.where(nearest == 2, 0.0, 1.0 - t))
    on_ab_bc = np.where(nearest == 0, t, np.where(nearest == 2, 1.0 - t, 0.0))
    bary[:, 1] = np.where(inside, v, on_ab_bc)
    bary[:, 2] = np.where(inside, w, np.where(nearest == 0, 0.0, t))
    return d2, bary


def _tie_tolerance(points: np.ndarray) -> np.ndarray:
    """Per point, the coordinate part of the tie tolerance (see :data:`TIE_TOLERANCE`)."""
    return TIE_TOLERANCE * np.abs(points).max(axis=1)


def _pick(row, face, dist, scale, sorted_faces: bool = False) -> np.ndarray:
    """Per row (``row`` sorted, every row present), the index of its closest pair.

    Among the pairs within ``TIE_TOLERANCE * dist + scale[row]`` of the row's smallest distance,
    the one with the smallest face index (``sorted_faces``: faces already increase within a row).
    """
    if row.size == scale.size:  # one pair per row
        return np.arange(row.size)
    starts = np.flatnonzero(np.r_[True, row[1:] != row[:-1]])
    least = np.minimum.reduceat(dist, starts)[row]
    tied = np.flatnonzero(dist <= least * (1.0 + TIE_TOLERANCE) + scale[row])
    if not sorted_faces:
        tied = tied[np.lexsort((face[tied], row[tied]))]
    return tied[np.r_[True, row[tied][1:] != row[tied][:-1]]]


def _corners(positions, faces, which) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The corners ``a, b, c`` of the faces ``faces[which]``, each a contiguous ``(m, 3)``."""
    return tuple(positions[faces[which, k]] for k in range(3))


def _closest_brute_force(points, positions, faces):
    """The reference's closest triangles: every point against every face, the tie rule.

    Returns ``(local face, barycentric, squared distance)`` per point.
    """
    q, f = points.shape[0], faces.shape[0]
    scale = _tie_tolerance(points)
    local = np.empty(q, dtype=np.int64)
    bary = np.empty((q, 3))
    d2 = np.empty(q)
    step = max(1, _CHUNK_PAIRS // f)
    for start in range(0, q, step):
        stop = min(q, start + step)
        rows = np.repeat(np.arange(stop - start), f)
        ids = np.tile(np.arange(f), stop - start)
        pd2, pb = _closest_points(points[start:stop][rows], *_corners(positions, faces, ids), True)
        pick = _pick(rows, ids, np.sqrt(pd2), scale[start:stop], sorted_faces=True)
        local[start:stop], bary[start:stop], d2[start:stop] = ids[pick], pb[pick], pd2[pick]
    return local, bary, d2
