"""The checker's own geometry, plain numpy, exact up to rounding and independent of
:mod:`dynnet.collision`: winding numbers, point-triangle distances and
segment-triangle crossings (section 2.2's penetration, measured again)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from dynnet.testing.checks.state import _S

__all__ = ["winding_numbers", "point_mesh_distance", "segments_cross_triangles"]


#: elements (points x triangles) handled per numpy block in the all-pairs kernels
_BLOCK = 400_000


def winding_numbers(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """The generalized winding number of each point w.r.t. a triangle mesh (solid angles).

    ``sum over triangles of Omega / (4 pi)`` with Van Oosterom and Strackee's formula
    ``tan(Omega / 2) = det[a b c] / (|a||b||c| + (a.b)|c| + (b.c)|a| + (c.a)|b|)``. For a closed
    outward-oriented mesh: 1 inside, 0 outside, 1/2 on the surface.

    >>> import trimesh
    >>> box = trimesh.creation.box()
    >>> winding_numbers(np.array([[0, 0, 0], [2.0, 0, 0]]), box.vertices, box.faces).round(12)
    array([1., 0.])
    """
    q = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    V = np.asarray(vertices, dtype=np.float64)
    F = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    out = np.zeros(len(q))
    if not len(F) or not len(q):
        return out
    A, B, C = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    step = max(1, _BLOCK // len(F))
    for s0 in range(0, len(q), step):
        p = q[s0 : s0 + step, None, :]
        a, b, c = A[None] - p, B[None] - p, C[None] - p
        la, lb, lc = (np.sqrt(np.einsum("qfi,qfi->qf", u, u)) for u in (a, b, c))
        det = np.einsum("qfi,qfi->qf", a, np.cross(b, c))
        den = (
            la * lb * lc
            + np.einsum("qfi,qfi->qf", a, b) * lc
            + np.einsum("qfi,qfi->qf", b, c) * la
            + np.einsum("qfi,qfi->qf", c, a) * lb
        )
        out[s0 : s0 + step] = np.arctan2(det, den).sum(axis=1) / (2.0 * np.pi)
    return out


def _closest_on_triangles(p, a, b, c):
    """Closest points on triangles (a, b, c) to points p, (..., 3) broadcast (Ericson 5.1.5)."""
    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = np.einsum("...i,...i", ab, ap), np.einsum("...i,...i", ac, ap)
    bp = p - b
    d3, d4 = np.einsum("...i,...i", ab, bp), np.einsum("...i,...i", ac, bp)
    cp = p - c
    d5, d6 = np.einsum("...i,...i", ab, cp), np.einsum("...i,...i", ac, cp)
    va = d3 * d6 - d5 * d4
    vb = d5 * d2 - d1 * d6
    vc = d1 * d4 - d3 * d2
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = va + vb + vc
        v_in = vb / denom
        w_in = vc / denom
        t_ab = d1 / (d1 - d3)
        t_ac = d2 / (d2 - d6)
        t_bc = (d4 - d3) / ((d4 - d3) + (d5 - d6))
    shape = np.broadcast_shapes(p.shape, a.shape)
    out = a + v_in[..., None] * ab + w_in[..., None] * ac
    out = np.broadcast_to(out, shape).copy()

    def put(mask, value):
        nonlocal out
        if np.any(mask):
            out = np.where(mask[..., None], np.broadcast_to(value, shape), out)

    # the regions, from the last applied (lowest priority) to the first (highest)
    put((va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0), b + t_bc[..., None] * (c - b))
    put((vb <= 0) & (d2 >= 0) & (d6 <= 0), a + t_ac[..., None] * ac)
    put((vc <= 0) & (d1 >= 0) & (d3 <= 0), a + t_ab[..., None] * ab)
    put((d6 >= 0) & (d5 <= d6), np.broadcast_to(c, shape))
    put((d3 >= 0) & (d4 <= d3), np.broadcast_to(b, shape))
    put((d1 <= 0) & (d2 <= 0), np.broadcast_to(a, shape))
    # degenerate triangles (denominator 0 inside): fall back to the nearest corner
    bad = ~np.isfinite(out).all(axis=-1)
    if np.any(bad):
        corners = np.stack(np.broadcast_arrays(a, b, c), axis=-2)
        dd = np.linalg.norm(corners - p[..., None, :], axis=-1)
        pick = np.take_along_axis(corners, dd.argmin(-1)[..., None, None], axis=-2)[..., 0, :]
        out = np.where(bad[..., None], pick, out)
    return out


def point_mesh_distance(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray):
    """Exact unsigned distance from each point to a triangle mesh (all pairs, in blocks).

    Returns ``(distance (q,), closest face (q,), closest point (q, 3))``.

    >>> import trimesh
    >>> box = trimesh.creation.box()
    >>> d, f, x = point_mesh_distance(np.array([[0.0, 0, 0.1], [2.0, 2.0, 0]]), box.vertices,
    ...                               box.faces)
    >>> d.round(6).tolist(), f.shape
    ([0.4, 2.12132], (2,))
    """
    q = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    V = np.asarray(vertices, dtype=np.float64)
    F = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    dist = np.full(len(q), np.inf)
    face = np.full(len(q), -1, dtype=np.int64)
    closest = np.full((len(q), 3), np.nan)
    if not len(F) or not len(q):
        return dist, face, closest
    A, B, C = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    step = max(1, _BLOCK // (4 * len(F)))
    for s0 in range(0, len(q), step):
        p = q[s0 : s0 + step, None, :]
        x = _closest_on_triangles(p, A[None], B[None], C[None])
        d = np.linalg.norm(x - p, axis=-1)
        j = d.argmin(axis=1)
        r = np.arange(len(j))
        dist[s0 : s0 + step] = d[r, j]
        face[s0 : s0 + step] = j
        closest[s0 : s0 + step] = x[r, j]
    return dist, face, closest


def _orient(a, b, c, d):
    """Six times the signed volume of tetrahedron (a, b, c, d)."""
    return np.einsum("...i,...i", np.cross(b - a, c - a), d - a)


def segments_cross_triangles(p0, p1, a, b, c) -> np.ndarray:
    """Whether segments (p0, p1) properly cross triangles (a, b, c), pairwise (all (n, 3)).

    Proper crossings only: the segment's ends strictly on opposite sides of the triangle's plane
    and the crossing point strictly inside the triangle; touching, coplanar or degenerate cases
    (within rounding of the pairs' extent, measured about their bounding box's centre, so a
    translation of the whole scene changes nothing) are not counted.
    """
    points = [np.asarray(q, dtype=np.float64).reshape(-1, 3) for q in (p0, p1, a, b, c)]
    every = np.concatenate(points)
    if not len(every):
        return np.zeros(0, dtype=bool)
    # work about the bounding box's centre, so the tolerance follows the extent, not the position
    centre = 0.5 * (every.min(axis=0) + every.max(axis=0))
    p0, p1, a, b, c = (q - centre for q in points)
    scale = max(1e-300, float(np.max(np.abs(every - centre))))
    tol = 1e-12 * scale**3
    s0, s1 = _orient(a, b, c, p0), _orient(a, b, c, p1)
    sides = ((s0 > tol) & (s1 < -tol)) | ((s0 < -tol) & (s1 > tol))
    u = _orient(p0, p1, a, b)
    v = _orient(p0, p1, b, c)
    w = _orient(p0, p1, c, a)
    inside = ((u > tol) & (v > tol) & (w > tol)) | ((u < -tol) & (v < -tol) & (w < -tol))
    return sides & inside


def _surface_edges(faces: np.ndarray) -> np.ndarray:
    e = np.sort(np.vstack([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    return np.unique(e, axis=0) if len(e) else e.reshape(0, 2)


def _bbox_overlap(lo1, hi1, lo2, hi2, pad=0.0):
    return bool(np.all(lo1 - pad <= hi2) and np.all(lo2 - pad <= hi1))


def _edge_triangle_crossings(Ve, E, Vt, T):
    """Pairs (edge row, triangle row) of proper crossings; broad phase by a KD-tree."""
    from scipy.spatial import cKDTree

    if not len(E) or not len(T):
        return np.zeros((0, 2), dtype=np.int64)
    p0, p1 = Ve[E[:, 0]], Ve[E[:, 1]]
    a, b, c = Vt[T[:, 0]], Vt[T[:, 1]], Vt[T[:, 2]]
    mid = 0.5 * (p0 + p1)
    cen = (a + b + c) / 3.0
    r_e = 0.5 * np.linalg.norm(p1 - p0, axis=1).max()
    r_t = max(np.linalg.norm(u - cen, axis=1).max() for u in (a, b, c))
    lists = cKDTree(mid).query_ball_tree(cKDTree(cen), r_e + r_t + 1e-12)
    counts = np.fromiter((len(x) for x in lists), dtype=np.int64, count=len(lists))
    if not counts.sum():
        return np.zeros((0, 2), dtype=np.int64)
    ei = np.repeat(np.arange(len(E)), counts)
    ti = np.fromiter((j for x in lists for j in x), dtype=np.int64, count=int(counts.sum()))
    hit = segments_cross_triangles(p0[ei], p1[ei], a[ti], b[ti], c[ti])
    return np.stack([ei[hit], ti[hit]], axis=1)


def _intersection_volumes(s: _S, objects) -> dict | None:
    try:
        import manifold3d
    except ImportError:
        return None
    solids = {}
    for b in objects:
        V, F, _ = s.object_mesh(b)
        try:
            mesh = manifold3d.Mesh64(
                vert_properties=np.ascontiguousarray(V, dtype=np.float64),
                tri_verts=np.ascontiguousarray(F, dtype=np.uint64),
            )
        except (AttributeError, TypeError):
            mesh = manifold3d.Mesh(
                vert_properties=np.ascontiguousarray(V, dtype=np.float32),
                tri_verts=np.ascontiguousarray(F, dtype=np.uint32),
            )
        m = manifold3d.Manifold(mesh)
        solids[b] = m if m.status() == manifold3d.Error.NoError else str(m.status())
    out = {}
    for i, a in enumerate(objects):
        for b in objects[i + 1 :]:
            ma, mb = solids[a], solids[b]
            if isinstance(ma, str) or isinstance(mb, str):
                out[(a, b)] = None
                continue
            out[(a, b)] = float((ma ^ mb).volume())
    return {"volumes": out, "solid_volumes": {
        b: (None if isinstance(m, str) else float(m.volume())) for b, m in solids.items()},
        "errors": {b: m for b, m in solids.items() if isinstance(m, str)}}  # fmt: skip
