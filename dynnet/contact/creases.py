"""Several constraints for a vertex in a crease: the extra contact rows of the converging mode.

The detector (:class:`~dynnet.collision.surface.SurfacePointDetector`) gives every contact vertex
one row: its closest point on the other surface. Where that surface is concave around the point
(a valley, or the dent a point load presses into a soft surface), the region outside it is the
*intersection* of the outside half-spaces of the faces there, so one row cannot hold the vertex
out: just above a valley the closest face flips from one side to the other as the vertex crosses
the valley's bisector, the contact direction flips with it, and with one force per vertex there is
no state the rounds can settle on (measured: a period-3 cycle of the max force 0.88, 3.50, 2.78 on
``block-edge-into-face@2x``, the wedge's edge vertices hopping between two faces of their dents).

The rule (a vertex-face contact per concave neighbour, as collision codes keep every
vertex-triangle pair within their activation distance): for a contact vertex ``x`` whose row is
on face ``f0``, every face ``f`` of the same object that shares a corner with ``f0`` gets a row
``(x, f)`` too when

* ``f`` is concave against ``f0`` (each one's centroid lies above the other's plane by more than
  :data:`CONCAVE_SINE` of their distance): outside the surface there means outside both;
* the projection ``c_f`` of ``x`` on ``f``'s plane lies in ``f`` (all barycentric weights >= 0):
  then ``f``'s plane is the local surface there;
* its plane gap ``g_f = n_f . (x - c_f)`` is below ``reach`` (the detector's band): near enough
  to matter.

Each such row is a contact like the detector's (its own force ``lambda >= 0``, ``+lambda n_f`` on
``x``, ``-beta_j lambda n_f`` on ``f``'s corners), keyed by ``(vertex, face)`` so its force carries
from round to round while the pair stays (:func:`carry`). At the valley both rows hold the vertex
and their forces add up to the combined direction that a single row could only flip around.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dynnet.collision.base import Correspondences
from dynnet.collision.surface.closest import _closest_points

#: A face counts as concave against a neighbour when each one's centroid lies above the other's
#: plane by more than this fraction of the distance between the centroids (about 3 degrees):
#: shallower creases give rows nearly parallel to the face's own, which only slow the rounds (mass
#: splitting shares each node among its rows; measured on mixed-materials at 1x: 113 rounds with
#: 1e-3, 70 with 0.05, as without crease rows; block-edge-into-face@2x 131 and 105).
CONCAVE_SINE = 0.05


def corner_rows(found: Correspondences) -> tuple[np.ndarray, np.ndarray]:
    """Each surface correspondence's four nodes ``(v, m1, m2, m3)`` and coefficients
    ``(1, -b1, -b2, -b3)``: ``+lambda n`` on the vertex, ``-b_m lambda n`` on corner ``m``."""
    c = len(found)
    nodes = np.empty((c, 4), dtype=np.int64)
    coefficients = np.empty((c, 4))
    nodes[:, 0] = found.vertices
    nodes[:, 1:] = found.targets.reshape(c, 3)
    coefficients[:, 0] = 1.0
    coefficients[:, 1:] = -found.weights.reshape(c, 3)
    return nodes, coefficients


@dataclass(frozen=True, eq=False)
class ContactRows:
    """Contact rows: per row its four nodes ``(v, m1, m2, m3)``, coefficients ``(1, -b1, -b2,
    -b3)``, unit normal, gap and face (for the key ``(vertex, face)``). An edge-edge row
    (:mod:`dynnet.contact.edges`) has nodes ``(a0, a1, b0, b1)``, coefficients ``(1 - s, s,
    -(1 - t), -t)`` and, in ``faces``, its key (< 0)."""

    nodes: np.ndarray  # (c, 4) int
    coefficients: np.ndarray  # (c, 4)
    normals: np.ndarray  # (c, 3)
    gaps: np.ndarray  # (c,)
    faces: np.ndarray  # (c,) int

    def __len__(self) -> int:
        return int(self.nodes.shape[0])

    @property
    def vertices(self) -> np.ndarray:
        return self.nodes[:, 0]

    @classmethod
    def empty(cls) -> ContactRows:
        return cls(np.zeros((0, 4), np.int64), np.zeros((0, 4)), np.zeros((0, 3)), np.zeros(0),
                   np.zeros(0, np.int64))  # fmt: skip

    @classmethod
    def of(cls, found: Correspondences) -> ContactRows:
        """The detector's rows (surface correspondences) as contact rows."""
        c = len(found)
        nodes, coefficients = corner_rows(found)
        return cls(nodes, coefficients, np.asarray(found.normals, float).reshape(c, 3),
                   np.asarray(found.gaps, float).reshape(c),
                   np.asarray(found.faces, np.int64).reshape(c))  # fmt: skip

    def keys(self, n_faces: int) -> np.ndarray:
        """``vertex * n_faces + face`` of a vertex-face row; an edge-edge row
        (:mod:`dynnet.contact.edges`) has its own negative key in ``faces``."""
        return np.where(self.faces >= 0, self.vertices * np.int64(n_faces) + self.faces,
                        self.faces)  # fmt: skip

    def join(self, other: ContactRows) -> ContactRows:
        names = ("nodes", "coefficients", "normals", "gaps", "faces")
        return ContactRows(*(np.concatenate([getattr(self, n), getattr(other, n)]) for n in names))

    def take(self, rows: np.ndarray) -> ContactRows:
        return ContactRows(self.nodes[rows], self.coefficients[rows], self.normals[rows],
                           self.gaps[rows], self.faces[rows])  # fmt: skip


def _unit_normals(positions, faces) -> tuple[np.ndarray, np.ndarray]:
    a, b, c = (positions[faces[:, k]] for k in range(3))
    normal = np.cross(b - a, c - a)
    length = np.linalg.norm(normal, axis=1)
    return normal / np.where(length > 0, length, 1.0)[:, None], (a + b + c) / 3.0


def faces_at(faces_all: np.ndarray, n_nodes: int) -> tuple[np.ndarray, np.ndarray]:
    """``(start, faces)``: the faces at each node, ``faces[start[v]:start[v + 1]]``."""
    nodes = faces_all.reshape(-1)
    order = np.argsort(nodes, kind="stable")
    start = np.searchsorted(nodes[order], np.arange(n_nodes + 1))
    return start, (order // 3).astype(np.int64)


def crease_rows(positions, faces_all, found: Correspondences, reach: float,
                adjacency=None) -> ContactRows:  # fmt: skip
    """The extra rows of the module's rule for the detector's rows ``found`` at ``positions``.

    ``adjacency``: :func:`faces_at` of ``faces_all`` (cached by the caller), else built here.
    """
    if not len(found):
        return ContactRows.empty()
    positions = np.asarray(positions, dtype=float)
    start, at_node = faces_at(faces_all, len(positions)) if adjacency is None else adjacency
    f0 = np.asarray(found.faces, np.int64)
    corners = faces_all[f0].reshape(-1)
    count = start[corners + 1] - start[corners]
    row = np.repeat(np.arange(len(found)).repeat(3), count)
    first = np.repeat(start[corners] - np.cumsum(count) + count, count)
    face = at_node[first + np.arange(int(count.sum()))]
    n_faces = np.int64(len(faces_all))
    key = np.sort(row * n_faces + face)  # distinct (row, face) pairs, as np.unique (faster)
    key = key[np.r_[True, key[1:] != key[:-1]]]
    row, face = key // n_faces, key % n_faces
    keep = face != f0[row]
    row, face = row[keep], face[keep]
    if not row.size:
        return ContactRows.empty()
    # each face's normal and centre once (row by row the same numbers)
    used, slot = np.unique(np.concatenate([face, f0[row]]), return_inverse=True)
    normal, centre = _unit_normals(positions, faces_all[used])
    n_f, centre_f = normal[slot[: face.size]], centre[slot[: face.size]]
    n_0, centre_0 = normal[slot[face.size :]], centre[slot[face.size :]]
    between = centre_f - centre_0
    distance = np.linalg.norm(between, axis=1)
    concave = (np.einsum("ij,ij->i", n_0, between) > CONCAVE_SINE * distance) & (
        np.einsum("ij,ij->i", n_f, -between) > CONCAVE_SINE * distance
    )
    # the concave pairs only (few) go on to the plane gap and the projection
    row, face, n_f = row[concave], face[concave], n_f[concave]
    x = positions[found.vertices[row]]
    a, b, c = (positions[faces_all[face, k]] for k in range(3))
    gap = np.einsum("ij,ij->i", n_f, x - a)
    projected = x - gap[:, None] * n_f
    bary = _barycentric(projected, a, b, c)
    accept = (gap < reach) & np.all(bary >= 0.0, axis=1)
    rows = np.flatnonzero(accept)
    nodes = np.empty((rows.size, 4), dtype=np.int64)
    nodes[:, 0] = found.vertices[row[rows]]
    nodes[:, 1:] = faces_all[face[rows]]
    coefficients = np.empty((rows.size, 4))
    coefficients[:, 0] = 1.0
    coefficients[:, 1:] = -bary[rows]
    return ContactRows(nodes, coefficients, n_f[rows], gap[rows], face[rows])


def _barycentric(p, a, b, c) -> np.ndarray:
    """Barycentric weights of points ``p`` in the planes of triangles ``abc`` (row by row)."""
    v0, v1, v2 = b - a, c - a, p - a
    d00 = np.einsum("ij,ij->i", v0, v0)
    d01 = np.einsum("ij,ij->i", v0, v1)
    d11 = np.einsum("ij,ij->i", v1, v1)
    d20 = np.einsum("ij,ij->i", v2, v0)
    d21 = np.einsum("ij,ij->i", v2, v1)
    denom = d00 * d11 - d01 * d01
    ok = denom > 0
    inv = 1.0 / np.where(ok, denom, 1.0)
    v = (d11 * d20 - d01 * d21) * inv
    w = (d00 * d21 - d01 * d20) * inv
    out = np.stack([1.0 - v - w, v, w], axis=1)
    out[~ok] = -1.0  # a degenerate face gives no row
    return out


def carry(
    previous: ContactRows | None,
    forces: np.ndarray | None,
    old_primary: int,
    current: ContactRows,
    primary: int,
    n_faces: int,
) -> tuple[np.ndarray, np.ndarray]:
    """``lambda`` of every current row, and the previous rows that must persist.

    A current row gets the force of the same ``(vertex, face)`` last round; else, for the first
    ``primary`` rows (the detector's, one per vertex, sorted by vertex; the previous rows' first
    ``old_primary``), the force of the vertex's detector row last round if that row's face is no
    longer among the current rows (the contact moved on to a neighbouring face: the same
    contact); else 0. A previous row with a force > 0 of a vertex that has no current row (it was
    pushed out of the contact band) persists (:func:`persisting_rows`): its force is released by
    the projected update as its gap opens, not at once.
    """
    out = np.zeros(len(current))
    if previous is None or forces is None or not len(previous):
        return out, np.zeros(0, np.int64)
    old_keys = previous.keys(n_faces)
    taken = np.zeros(len(previous), dtype=bool)
    if len(current):
        order = np.argsort(old_keys, kind="stable")
        sorted_keys = old_keys[order]
        keys = current.keys(n_faces)
        at = np.minimum(np.searchsorted(sorted_keys, keys), len(sorted_keys) - 1)
        same = sorted_keys[at] == keys
        out[same] = forces[order[at[same]]]
        taken[order[at[same]]] = True
        # the detector's rows: one per vertex, sorted by vertex
        old_v = previous.vertices[:old_primary]
        rows = np.flatnonzero(~same[:primary])
        if rows.size and old_primary:
            v = current.vertices[rows]
            j = np.minimum(np.searchsorted(old_v, v), old_primary - 1)
            had = (old_v[j] == v) & ~taken[j]
            rows, j = rows[had], j[had]
            out[rows] = forces[j]
            taken[j] = True
    # a vertex with no current row keeps its rows' forces (it was pushed out of the band in one
    # round); a vertex with current rows has its load on them. (An edge-edge row, negative key,
    # is kept by its own rule: dynnet.contact.edges.)
    orphan = (previous.faces >= 0) & ~np.isin(previous.vertices, current.vertices)
    return out, np.flatnonzero(~taken & (np.asarray(forces) > 0) & orphan)


def persisting_rows(
    positions, faces_all, rows: ContactRows, margin: float
) -> tuple[np.ndarray, ContactRows]:
    """Which of last round's ``rows`` (kept for their force, :func:`carry`) persist, and their
    geometry now: the vertex against the closest point of the same face, along that face's
    normal. A row persists only while its gap exceeds ``margin``: its force then only falls
    (the projected update takes off what the opened gap asks), and it ends at 0. Returns the
    persisting rows' indices and the rows."""
    if not len(rows):
        return np.zeros(0, np.int64), ContactRows.empty()
    positions = np.asarray(positions, dtype=float)
    corners = faces_all[rows.faces]
    normal, _ = _unit_normals(positions, corners)
    a, b, c = (positions[corners[:, k]] for k in range(3))
    x = positions[rows.vertices]
    bary = _closest_points(x, a, b, c, barycentric=True)[1]
    point = bary[:, 0:1] * a + bary[:, 1:2] * b + bary[:, 2:3] * c
    gap = np.einsum("ij,ij->i", normal, x - point)
    keep = np.flatnonzero(gap > margin)
    nodes = np.concatenate([rows.vertices[keep, None], corners[keep]], axis=1)
    coefficients = np.concatenate([np.ones((keep.size, 1)), -bary[keep]], axis=1)
    return keep, ContactRows(nodes, coefficients, normal[keep], gap[keep], rows.faces[keep])
