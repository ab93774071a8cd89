"""The normals of a contact and the sign of its gap: face normals, the angle-weighted
pseudo-normals of edges and vertices, the smoothed normal field, and which side of
the surface a vertex is on (inside: penetrating, section 2.2)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dynnet.collision.surface.closest import _corners, _cross, _norm2

__all__ = ["FEATURE_TOLERANCE", "DIRECTION_TOLERANCE", "NORMALS", "SMOOTHING"]


#: A closest point's barycentric weight at or below this counts as zero: the point lies on the
#: triangle's edge opposite that corner, or (two of them) on its third corner. The point-triangle
#: kernel gives exact zeros off the interior; this only absorbs rounding (a projection that lands
#: on an edge), and misreading a point that near an edge changes neither the sign nor the
#: direction of its contact (see :func:`_pseudo_normals`).
FEATURE_TOLERANCE = 1e-9


#: Below this distance to its closest point, relative to the triangle's longest edge, a vertex
#: counts as on the surface: its contact direction is the feature's pseudo-normal instead of
#: ``(x - c) / |x - c|``.
DIRECTION_TOLERANCE = 1e-6


#: The contact direction rules (:func:`_normals_and_gaps`).
NORMALS = ("smooth", "feature")


#: Width of the smoothed normals' turns, in barycentric weight (:func:`_smooth_normals`): within
#: it of an edge the contact direction turns from the face's normal to the edge's pseudo-normal,
#: within it of a corner (and fading over as much again) to the corner's.
SMOOTHING = 0.1


@dataclass(frozen=True, eq=False)
class _Adjacency:
    """Which faces meet at each edge and at each vertex of the surfaces (per topology).

    Edges are the unordered corner pairs of the faces; a closed manifold surface has two faces at
    every edge, an open one has one at its border (its pseudo-normal is then that face's normal).
    """

    edge_of: np.ndarray  # (f, 3) the edge opposite each corner of each face
    edge_start: np.ndarray  # (e + 1,) offsets into edge_faces
    edge_faces: np.ndarray  # the faces at each edge, edge by edge
    vertex_start: np.ndarray  # (n + 1,) offsets into vertex_faces
    vertex_faces: np.ndarray  # the faces at each vertex, vertex by vertex
    vertex_corner: np.ndarray  # the vertex's corner (0, 1, 2) in each of those faces


def _adjacency(faces: np.ndarray, n_nodes: int) -> _Adjacency:
    """The edge -> faces and vertex -> faces tables of ``faces`` ``(f, 3)``."""
    f = faces.shape[0]
    # the edge opposite corner k joins the other two corners
    pairs = np.stack([faces[:, [1, 2]], faces[:, [2, 0]], faces[:, [0, 1]]], axis=1)  # (f, 3, 2)
    pairs = np.sort(pairs.reshape(-1, 2), axis=1)
    # the edges numbered as np.unique(pairs, axis=0) would, by one integer key per pair (faster)
    unique, edge = np.unique(pairs[:, 0] * np.int64(n_nodes) + pairs[:, 1], return_inverse=True)
    edge = edge.reshape(-1)
    order = np.argsort(edge, kind="stable")
    edge_start = np.searchsorted(edge[order], np.arange(unique.shape[0] + 1))
    corner_face = np.repeat(np.arange(f, dtype=np.int64), 3)
    nodes = faces.reshape(-1)
    by_vertex = np.argsort(nodes, kind="stable")
    vertex_start = np.searchsorted(nodes[by_vertex], np.arange(n_nodes + 1))
    return _Adjacency(edge.reshape(f, 3), edge_start, corner_face[order], vertex_start,
                      corner_face[by_vertex], np.tile(np.arange(3), f)[by_vertex])  # fmt: skip


def _face_normals(positions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit outward normals of the triangles ``faces`` ``(m, 3)`` (zero for a degenerate one)."""
    a, b, c = positions[faces[:, 0]], positions[faces[:, 1]], positions[faces[:, 2]]
    normal = _cross(b - a, c - a)
    length = np.sqrt(_norm2(normal))
    return normal / np.where(length > 0, length, 1.0)[:, None]


def _gather(start: np.ndarray, items: np.ndarray, keys: np.ndarray):
    """The items ``items[start[k]:start[k + 1]]`` of every key, and the row each belongs to."""
    first, count = start[keys], start[keys + 1] - start[keys]
    owner = np.repeat(np.arange(keys.size), count)
    at = np.repeat(first - np.cumsum(count) + count, count) + np.arange(int(count.sum()))
    return owner, at


def _pseudo_normals(positions, faces_all, adjacency: _Adjacency, face, bary) -> np.ndarray:
    """The angle-weighted pseudo-normal (not normalised) of the feature each point lies on.

    Baerentzen and Aanaes, "Signed distance computation using the angle weighted pseudonormal"
    (IEEE TVCG 11(3), 2005): a point of face ``face`` with barycentric weights ``bary`` lies on
    the face's interior (all weights above :data:`FEATURE_TOLERANCE`), on the edge opposite the
    one corner whose weight is not (its pseudo-normal: the sum of the unit normals of the faces
    at the edge, each weighted by its angle pi), or on the corner whose weight is the only one
    above it (the sum of the unit normals of the faces at the vertex, each weighted by its angle
    there, from the current positions). For a closed surface, the sign of that pseudo-normal
    dotted with ``x - c``, ``c`` the closest point of ``x``, is the sign of ``x``'s signed
    distance (their Theorem 1).
    """
    out = _face_normals(positions, faces_all[face])
    on = bary > FEATURE_TOLERANCE  # (m, 3)
    count = on.sum(axis=1)
    edge_rows = np.flatnonzero(count == 2)
    if edge_rows.size:
        opposite = np.argmin(on[edge_rows], axis=1)
        edge = adjacency.edge_of[face[edge_rows], opposite]
        out[edge_rows] = _edge_pseudo_normals(positions, faces_all, adjacency, edge)
    vertex_rows = np.flatnonzero(count == 1)
    if vertex_rows.size:
        corner = np.argmax(on[vertex_rows], axis=1)
        vertex = faces_all[face[vertex_rows], corner]
        out[vertex_rows] = _vertex_pseudo_normals(positions, faces_all, adjacency, vertex)
    return out


def _edge_pseudo_normals(positions, faces_all, adjacency: _Adjacency, edges) -> np.ndarray:
    """The pseudo-normals (not normalised) of ``edges``: the sum of the unit normals of the faces
    at each (each weighted by its angle, pi, there; Baerentzen and Aanaes)."""
    owner, at = _gather(adjacency.edge_start, adjacency.edge_faces, edges)
    total = np.zeros((len(edges), 3))
    np.add.at(total, owner, _face_normals(positions, faces_all[adjacency.edge_faces[at]]))
    return total


def _vertex_pseudo_normals(positions, faces_all, adjacency: _Adjacency, vertices) -> np.ndarray:
    """The angle-weighted pseudo-normals (not normalised) of ``vertices``: the sum of the unit
    normals of the faces at each, weighted by the face's angle there (Baerentzen and Aanaes)."""
    owner, at = _gather(adjacency.vertex_start, adjacency.vertex_faces, vertices)
    incident = faces_all[adjacency.vertex_faces[at]]
    k = adjacency.vertex_corner[at]
    rows = np.arange(at.size)
    p = positions[incident[rows, k]]
    u = positions[incident[rows, (k + 1) % 3]] - p
    w = positions[incident[rows, (k + 2) % 3]] - p
    cross = _cross(u, w)
    area = np.sqrt(_norm2(cross))
    angle = np.arctan2(area, np.einsum("ij,ij->i", u, w))
    total = np.zeros((len(vertices), 3))
    np.add.at(total, owner, (angle / np.where(area > 0, area, 1.0))[:, None] * cross)
    return total


def _smoothstep(t: np.ndarray) -> np.ndarray:
    """``3 t^2 - 2 t^3`` of ``t`` clipped to [0, 1]: 0, 1 and flat at both ends."""
    t = np.clip(t, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def _unit_rows(vectors: np.ndarray) -> np.ndarray:
    length = np.sqrt(_norm2(vectors))
    return vectors / np.where(length > 0, length, 1.0)[:, None]


def _smooth_normals(positions, faces_all, adjacency: _Adjacency, face, bary) -> np.ndarray:
    """The smoothed unit outward normal of the other surface at each point (face, weights).

    A field over the surface that is continuous across edges and corners and exact on its flat
    parts, built from the unit normal ``n_f`` of the face, the unit pseudo-normals ``N_e`` of its
    edges and ``N_k`` of its corners (:func:`_edge_pseudo_normals`,
    :func:`_vertex_pseudo_normals`; Baerentzen and Aanaes 2005). With ``d`` =
    :data:`SMOOTHING`, ``S`` the smoothstep and ``b_k`` the barycentric weights:

    * corner weights ``v_k = 1 - S((1 - d - b_k) / d)``: 1 within ``d`` of corner ``k`` (in
      barycentric weight), 0 beyond ``2 d``;
    * edge weights ``e_k = 1 - S(b_k / d)`` for the edge opposite corner ``k``: 1 on it, 0
      beyond ``d``;
    * ``n = unit(sum_k v_k N_k + (1 - sum_k v_k) unit(sum_k e_k N_e_k + max(0, 1 - sum_k e_k)
      n_f))``.

    On an edge it depends only on the edge's own pseudo-normal and its two corners' (where a
    second edge's weight is not zero the corner's weight is 1), so the two faces at an edge give
    the same normal there, and every face at a corner gives ``N_k`` at it. In a face's interior it
    is ``n_f``; near an edge it turns to ``N_e``, near a corner to ``N_k``: a crease or a corner
    of the other surface is rounded over ``d`` of a face's height, so the contact direction of a
    vertex turns continuously as its closest point moves over it.
    """
    corners = faces_all[face]
    face_normal = _face_normals(positions, corners)
    unique, inverse = np.unique(corners, return_inverse=True)
    vertex_normal = _unit_rows(_vertex_pseudo_normals(positions, faces_all, adjacency, unique))
    vertex_normal = vertex_normal[inverse.reshape(corners.shape)]  # (r, 3 corners, 3)
    edges = adjacency.edge_of[face]
    unique, inverse = np.unique(edges, return_inverse=True)
    edge_normal = _unit_rows(_edge_pseudo_normals(positions, faces_all, adjacency, unique))
    edge_normal = edge_normal[inverse.reshape(edges.shape)]  # (r, 3 edges, 3)
    d = SMOOTHING
    corner_weight = 1.0 - _smoothstep((1.0 - d - bary) / d)
    edge_weight = 1.0 - _smoothstep(bary / d)
    rest = np.maximum(0.0, 1.0 - edge_weight.sum(axis=1))
    edge_part = np.einsum("rk,rkx->rx", edge_weight, edge_normal) + rest[:, None] * face_normal
    edge_part = _unit(edge_part, face_normal)
    normal = (np.einsum("rk,rkx->rx", corner_weight, vertex_normal)
              + (1.0 - corner_weight.sum(axis=1))[:, None] * edge_part)  # fmt: skip
    return _unit(normal, face_normal)


def _unit(vectors: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    """``vectors`` normalised; ``fallback`` (unit) where a vector is zero."""
    length = np.sqrt(_norm2(vectors))
    zero = length <= 0
    unit = vectors / np.where(zero, 1.0, length)[:, None]
    unit[zero] = fallback[zero]
    return unit


def _signs(positions, faces_all, adjacency, points, face, bary, closest, inside) -> np.ndarray:
    """Each vertex's side of the other surface, -1 (inside) or +1, from its closest point.

    -1 where the vertex is known to be inside (a contact beyond the band, found by the inside
    test); else the sign of ``p . (x - c)``, ``c`` the closest point (face ``face``, weights
    ``bary``) and ``p`` the angle-weighted pseudo-normal of its feature (:func:`_pseudo_normals`),
    + on a tie (a vertex on the surface).
    """
    pseudo = _pseudo_normals(positions, faces_all, adjacency, face, bary)
    outward = np.einsum("ij,ij->i", pseudo, points - closest) >= 0
    return np.where(inside | ~outward, -1.0, 1.0)


def _kept(hysteresis, points, positions, faces_all, old_face, old_bary, old_d2, d2, sign):
    """Which vertices keep last round's triangle ``old_face`` (the hysteresis), and its point.

    Kept while (1) its distance is within ``hysteresis`` of the closest one's (``d2``, squared),
    (2) its closest point lies in its interior (every weight above :data:`FEATURE_TOLERANCE`):
    then that point is a local closest point of the surface and ``x - c`` lies along the
    triangle's normal, and (3) that normal agrees with the vertex's ``sign``,
    ``sign n . (x - c) >= 0``. The kept contact is then that face's: direction its normal, gap
    ``n . (x - c)``. A triangle whose closest point is on its border is not kept: the vertex has
    moved off it, to a neighbour that meets it there (one and the same contact), or around an
    edge or a corner (the closest feature's contact is the right one).
    """
    a, b, c = _corners(positions, faces_all, old_face)
    near = old_bary[:, 0:1] * a + old_bary[:, 1:2] * b + old_bary[:, 2:3] * c
    normal = _face_normals(positions, faces_all[old_face])
    keep = (
        (np.sqrt(old_d2) <= np.sqrt(d2) + hysteresis)
        & np.all(old_bary > FEATURE_TOLERANCE, axis=1)
        & (sign * np.einsum("ij,ij->i", normal, points - near) >= 0)
    )
    return keep, near


def _normals_and_gaps(positions, faces_all, adjacency, points, face, bary, closest, sign, rule):
    """The contact direction ``n`` and signed gap ``g`` of each row, ``g = n . (x - c)``.

    With ``s`` the vertex's side (:func:`_signs`) and ``c`` the row's point (the closest, or on
    last round's triangle kept by :func:`_kept`), by ``rule``:

    * ``"smooth"``: ``n`` the other surface's smoothed normal at ``c`` (:func:`_smooth_normals`),
      ``g = n . (x - c)``: the offset measured along the direction the contact force acts in, so
      the gap changes as the force update expects it to (its gradient in ``x`` is ``n`` while
      ``c`` stays on a flat face, an edge or a corner). Its sign is ``s`` (outside a convex edge
      or corner the smoothed normal lies within 90 degrees of ``x - c``; inside or in a dent,
      near the face's); its size is ``|x - c|`` where the direction is the face's, less (by the
      cosine of the angle between them) where it turns. Where ``n`` would put the vertex on the
      wrong side (``s g < 0``: a degenerate, knife-sharp feature), the ``"feature"`` row instead.
    * ``"feature"``: the gradient of the signed distance, ``n = s (x - c) / |x - c|``, while
      ``|x - c|`` is above :data:`DIRECTION_TOLERANCE` times the row triangle's longest edge;
      below, the normalised pseudo-normal of ``c``'s feature (:func:`_pseudo_normals`; the face's
      normal where that is zero); ``g = s |x - c|``. ``n`` is continuous as ``x`` moves around
      an edge or a corner at a distance, but not as ``g`` goes to 0 there nor where the closest
      point jumps (the medial axis).

    Where ``c`` is in a face's interior both give that face's normal and the distance on flat
    parts of a surface.
    """
    diff = points - closest
    distance = np.sqrt(_norm2(diff))
    if rule == "feature":
        return _feature_normals(positions, faces_all, adjacency, face, bary, diff, distance,
                                sign), sign * distance  # fmt: skip
    normal = _smooth_normals(positions, faces_all, adjacency, face, bary)
    gap = np.einsum("ij,ij->i", normal, diff)
    wrong = np.flatnonzero(sign * gap < 0)
    if wrong.size:
        normal[wrong] = _feature_normals(positions, faces_all, adjacency, face[wrong],
                                         bary[wrong], diff[wrong], distance[wrong],
                                         sign[wrong])  # fmt: skip
        gap[wrong] = sign[wrong] * distance[wrong]
    return normal, gap


def _feature_normals(positions, faces_all, adjacency, face, bary, diff, distance, sign):
    """The ``"feature"`` direction of :func:`_normals_and_gaps`, ``diff = x - c``."""
    tri = positions[faces_all[face]]
    sides = tri - tri[:, [1, 2, 0]]
    longest = np.sqrt(np.einsum("rkx,rkx->rk", sides, sides).max(axis=1))
    far = distance > DIRECTION_TOLERANCE * longest
    normal = np.empty_like(diff)
    normal[far] = (sign[far] / distance[far])[:, None] * diff[far]
    near = np.flatnonzero(~far)
    if near.size:
        fallback = _face_normals(positions, faces_all[face[near]])
        pseudo = _pseudo_normals(positions, faces_all, adjacency, face[near], bary[near])
        normal[near] = _unit(pseudo, fallback)
    return normal
