"""Edge-edge contact: rows that keep a surface edge from passing through another body's edge.

Vertex-face rows (the detector's, :mod:`dynnet.contact.creases`) keep every surface *vertex*
outside the other bodies. Where two convex features meet (a body's ridge pressed into the facets
of another, or facets draped over a ridge), both edges' ends can lie outside while the edges cut
through each other: measured on ``sphere-into-edge@2x`` with only vertex rows, 8 edge-triangle
crossings, every one a sphere edge over the cube's ridge crossing a cube edge.

The rule (an edge-edge contact of collision codes, IPC's ``EA_EB`` distance type): for an edge
``a0 a1`` of one body and an edge ``b0 b1`` of another, the closest points of their lines,
``pa = (1 - s) a0 + s a1`` and ``pb = (1 - t) b0 + t b1``, and

* the normal ``n = (a1 - a0) x (b1 - b0) / |...|``, oriented from ``b``'s body toward ``a``'s by
  the edges' outward pseudo-normals (``n . (N_b - N_a) > 0``; the closest-point difference
  would flip as the edges pass through each other, the cross product does not);
* the signed gap ``g = n . (pa - pb)`` (< 0: the edges cross), which is continuous while the
  edges pass through each other;
* the row: nodes ``(a0, a1, b0, b1)``, coefficients ``(1 - s, s, -(1 - t), -t)``: ``+(1 - s)
  lambda n`` on ``a0``, ... , ``-t lambda n`` on ``b1``; its forces sum to zero and ``g`` is
  ``sum_j c_j n . x_j``, so every engine treats it like a vertex-face row.

Activation is continuous (a row appearing or vanishing with a force on it is what kept the rounds
from settling when this was tried without it, session 4):

* a pair gets a new row, at force 0, only where both closest points are inside the edges
  (``0 <= s, t <= 1``), the edges cross at more than :data:`MIN_SINE`, both are convex and
  facing (:data:`MIN_CONVEX`, :data:`MIN_FACING`) and ``g`` is below the gap the row
  holds (``start``, :data:`EDGE_GAP` of the margin; it starts without force, as its force
  update would leave it while the gap is above that: a row that exists earlier only takes a
  share of its nodes' mass splitting; measured with rows from the reach, band plus margin, on:
  the 1x rounds of ``three-objects`` took 217 instead of 52, ``mixed-materials`` 224 instead
  of 70) and above ``-reach`` (a pair whose lines are farther apart is no contact, however its
  normal is oriented: deeper crossings are first undone by the vertex-face rows of the
  vertices inside);
* a row that carried a force last round is *held* while ``s`` and ``t`` stay within
  :data:`HOLD` of ``[0, 1]`` (weights clipped to ``[0, 1]``), the edges are not near parallel
  (:data:`HOLD_SINE`), both are still convex (at all: below the new rows' threshold too) and
  ``g`` is below ``reach``; its force is carried (key: the pair of edges) and its normal
  oriented as last round's, whatever the pseudo-normals do meanwhile (pressed into each other
  the edges dent and their pseudo-normals turn: held rows oriented by them flipped with a force
  on them). A held row whose gap opens past the margin loses its force by the projected update,
  and with it the hold. (Holding rows whose edges turned concave too was measured: the rounds
  then stalled on ``cylinder-across-edge`` at 2x and 3x and ``block-edge-into-face@3x``, which
  converge with the rule as it is);
* past that, it is *kept* with its last normal while the force is released (at least half a round,
  :data:`dynnet.contact.force.RELEASE`), as the crease module's kept rows are.

Near parallel edges (IPC mollifies the barrier there) get no new row: their closest points are
ill-defined, and the vertex-face rows of their ends hold them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from dynnet.contact.creases import ContactRows

#: A new edge-edge row needs the edges to cross at more than this sine of their angle.
MIN_SINE = 0.2

#: A held row (a force last round) lasts while its edges cross at more than this sine.
HOLD_SINE = 0.1

#: A held row lasts while its closest points stay within this share of an edge beyond its ends.
HOLD = 0.1

#: A new row needs its normal within about 60 degrees of the direction between the bodies (the
#: edges' outward pseudo-normals): two edges nearly tangent to the contact plane, as where one
#: surface's edge passes over another's.
MIN_FACING = 0.5

#: A new row needs both edges convex (each face's centroid below the other's plane by this sine,
#: about 1 degree). An edge can pass through another body with both ends outside only across a
#: convex edge of that body, and only where it is convex itself
#: (the other edge enters one of its faces and leaves through the other): flat and concave edges
#: get no row (on flat contact patches such rows would only repeat the vertex-face rows there:
#: measured on sphere-into-edge at 1x, 85 rows, 72 with a force, and a period-4 cycle).
MIN_CONVEX = 0.01


#: The gap an edge-edge row holds its edges at, as a share of the contacts' margin (the small
#: default gap of this rule: 0.005 L with the mode's margin 0.1 L; above 0, since the certificate
#: counts touching edges as crossing). The vertex-face rows hold every vertex at the margin,
#: which keeps most edges off the other surface already; the edge-edge rows are the net below it
#: where an edge over a sharp ridge sags past the margin. Measured, 1x rounds (before these rows:
#: mixed-materials 70, paper-rigid-sphere 82, paper 72, three-objects 52): with 1 (the full
#: margin) 176, 121, 127, 211; with 0.25 131, 104, 72, 60; 0.1: 106, 93; 0.05: 97, 92 (and
#: sphere-into-edge@2x still converged, in 308 rounds; 71 with 1, 122 with 0.25).
EDGE_GAP = 0.05


def target_gaps(rows: ContactRows, margin: float) -> np.ndarray:
    """The gap every row is driven to: ``margin`` for a vertex-face row, ``EDGE_GAP * margin``
    for an edge-edge row (negative key)."""
    return np.where(rows.faces < 0, EDGE_GAP * margin, margin)


@dataclass(frozen=True, eq=False)
class SurfaceEdges:
    """The surface edges of every body (``i < j``), each edge's object and its one or two faces."""

    edges: np.ndarray  # (e, 2) int, node ids
    faces: np.ndarray  # (e, 2) int, the faces on either side (the first twice on an open border)
    objects: np.ndarray  # (e,) int

    @classmethod
    def of(cls, faces: np.ndarray, face_object: np.ndarray) -> SurfaceEdges:
        faces = np.asarray(faces, dtype=np.int64)
        pairs = np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
        owner = np.repeat(np.arange(len(faces)), 3)
        edges, first, inverse = np.unique(pairs, axis=0, return_index=True, return_inverse=True)
        inverse = inverse.reshape(-1)
        second = np.array(owner[first])
        other = np.flatnonzero(np.arange(len(pairs)) != first[inverse])
        second[inverse[other]] = owner[other]
        both = np.stack([owner[first], second], axis=1)
        return cls(edges, both, np.asarray(face_object, np.int64)[owner[first]])

    def keys(self, first: np.ndarray, second: np.ndarray) -> np.ndarray:
        """The row key of the pair of edges ``(first, second)``: negative, so that it never
        equals a vertex-face row's key (:meth:`ContactRows.keys`)."""
        return -(1 + first * np.int64(len(self.edges)) + second)

    def pair_of(self, keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        code = -np.asarray(keys, np.int64) - 1
        return code // len(self.edges), code % len(self.edges)


def _unit(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    length = np.linalg.norm(v, axis=1)
    return v / np.where(length > 0, length, 1.0)[:, None], length


def _pseudo_normals(positions, faces_all, edges: SurfaceEdges, which):
    """The outward pseudo-normal of every edge ``which`` (its two faces' unit normals summed)
    and how convex the edge is: the sine by which each face's centroid lies below the other's
    plane (the smaller of the two; > 0 convex, < 0 concave, 0 flat)."""
    normal, centre = [], []
    for side in (0, 1):
        corners = faces_all[edges.faces[which, side]]
        a, b, c = (positions[corners[:, k]] for k in range(3))
        normal.append(_unit(np.cross(b - a, c - a))[0])
        centre.append((a + b + c) / 3.0)
    between, distance = _unit(centre[1] - centre[0])
    below = np.minimum(-np.einsum("ij,ij->i", normal[0], between),
                       np.einsum("ij,ij->i", normal[1], between))  # fmt: skip
    return normal[0] + normal[1], np.where(distance > 0, below, 0.0)


def _line_parameters(a0, a1, b0, b1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``s``, ``t`` of the closest points of the lines ``a0 a1`` and ``b0 b1`` and the sine of
    their angle (rows; 0 and 0 for parallel lines)."""
    d1, d2, r = a1 - a0, b1 - b0, a0 - b0
    a = np.einsum("ij,ij->i", d1, d1)
    e = np.einsum("ij,ij->i", d2, d2)
    b = np.einsum("ij,ij->i", d1, d2)
    c = np.einsum("ij,ij->i", d1, r)
    f = np.einsum("ij,ij->i", d2, r)
    den = a * e - b * b
    ok = den > 1e-12 * a * e
    inv = np.where(ok, 1.0 / np.where(ok, den, 1.0), 0.0)
    s = (b * f - c * e) * inv
    t = (a * f - b * c) * inv
    sine = np.sqrt(np.maximum(den, 0.0) / np.maximum(a * e, 1e-300))
    return s, t, sine


class EdgeContact:
    """The edge-edge rows of the module's rule for one network's surface (its edges cached).

    Parameters
    ----------
    faces : (f, 3) int
        The surface triangles of every body, outward.
    face_object : (f,) int
        The body of each face.
    """

    def __init__(self, faces: np.ndarray, face_object: np.ndarray):
        #: the array it was built from (callers cache one per topology)
        self.source = faces
        self.faces = np.asarray(faces, dtype=np.int64)
        self.edges = SurfaceEdges.of(self.faces, face_object)
        self._by_object = [np.flatnonzero(self.edges.objects == o)
                           for o in range(int(self.edges.objects.max(initial=-1)) + 1)]  # fmt: skip

    def _candidates(self, positions, reach) -> tuple[np.ndarray, np.ndarray]:
        """Pairs of edges of different bodies whose midpoints are near enough to be within
        ``reach`` of each other, ``(first, second)`` with ``first``'s body the lower."""
        e = self.edges.edges
        p, q = positions[e[:, 0]], positions[e[:, 1]]
        middle, half = 0.5 * (p + q), 0.5 * np.linalg.norm(q - p, axis=1)
        firsts, seconds = [], []
        groups = self._by_object
        for i, ea in enumerate(groups):
            for eb in groups[i + 1 :]:
                if not len(ea) or not len(eb):
                    continue
                lo = np.maximum(p[ea].min(0), p[eb].min(0)) - reach - 2 * half.max()
                hi = np.minimum(p[ea].max(0), p[eb].max(0)) + reach + 2 * half.max()
                na = ea[np.all((middle[ea] >= lo) & (middle[ea] <= hi), axis=1)]
                nb = eb[np.all((middle[eb] >= lo) & (middle[eb] <= hi), axis=1)]
                if not len(na) or not len(nb):
                    continue
                radius = reach + half[na].max() + half[nb].max()
                tree_a, tree_b = cKDTree(middle[na]), cKDTree(middle[nb])
                pairs = tree_a.sparse_distance_matrix(tree_b, radius, output_type="ndarray")
                firsts.append(na[pairs["i"]])
                seconds.append(nb[pairs["j"]])
        if not firsts:
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        return np.concatenate(firsts), np.concatenate(seconds)

    def rows(self, positions, reach: float, held: ContactRows | None = None,
             held_forces=None, start: float | None = None,
             ) -> tuple[ContactRows, ContactRows, np.ndarray]:  # fmt: skip
        """The edge-edge rows at ``positions``, and the kept ones.

        ``held``, ``held_forces``: last round's rows (any kind; the edge-edge ones are those with
        a negative key) and their forces. ``start``: a new row needs its gap below it (default
        ``reach``; the force contact passes its margin, see the module doc). Returns ``(rows,
        kept, kept_rows)``: the rows of the rule (new and held), the rows kept for release (a
        force last round, no longer held; their last normal) and the indices into ``held`` they
        come from.
        """
        positions = np.asarray(positions, dtype=float)
        first, second = self._candidates(positions, reach)
        held_first = held_second = np.zeros(0, np.int64)
        held_index = np.zeros(0, np.int64)
        if held is not None and len(held) and held_forces is not None:
            ee = np.flatnonzero((held.faces < 0) & (np.asarray(held_forces) > 0))
            held_first, held_second = self.edges.pair_of(held.faces[ee])
            held_index = ee
        n_held = len(held_first)
        first = np.r_[held_first, first]
        second = np.r_[held_second, second]
        keys = self.edges.keys(first, second)
        keys, unique = np.unique(keys, return_index=True)  # a held pair first (its index)
        first, second = first[unique], second[unique]
        was_held = unique < n_held
        e = self.edges.edges
        a0, a1 = positions[e[first, 0]], positions[e[first, 1]]
        b0, b1 = positions[e[second, 0]], positions[e[second, 1]]
        s, t, sine = _line_parameters(a0, a1, b0, b1)
        inside = (s >= 0) & (s <= 1) & (t >= 0) & (t <= 1) & (sine > MIN_SINE)
        near = (s >= -HOLD) & (s <= 1 + HOLD) & (t >= -HOLD) & (t <= 1 + HOLD) & (sine > HOLD_SINE)
        s, t = np.clip(s, 0.0, 1.0), np.clip(t, 0.0, 1.0)
        pa = a0 + s[:, None] * (a1 - a0)
        pb = b0 + t[:, None] * (b1 - b0)
        normal, _ = _unit(np.cross(a1 - a0, b1 - b0))
        outward_b, convex_b = _pseudo_normals(positions, self.faces, self.edges, second)
        outward_a, convex_a = _pseudo_normals(positions, self.faces, self.edges, first)
        outward, _ = _unit(outward_b - outward_a)
        facing = np.einsum("ij,ij->i", normal, outward)
        # a held row keeps its orientation (the pseudo-normals can turn past it in a dent)
        reference = outward.copy()
        reference[was_held] = held.normals[held_index[unique[was_held]]] if n_held else 0.0
        normal *= np.where(np.einsum("ij,ij->i", normal, reference) < 0, -1.0, 1.0)[:, None]
        gap = np.einsum("ij,ij->i", normal, pa - pb)
        convex = np.minimum(convex_a, convex_b)
        start = reach if start is None else start
        new = (inside & (np.abs(facing) > MIN_FACING) & (convex > MIN_CONVEX) & (gap > -reach)
               & (gap < start))  # fmt: skip
        accept = (gap < reach) & np.where(was_held, near & (convex > 0.0), new)
        rows = self._make(first[accept], second[accept], s[accept], t[accept], normal[accept],
                          gap[accept], keys[accept])  # fmt: skip
        # a held pair no longer held: kept along its last normal while its force is released
        lost = np.flatnonzero(~accept & was_held)
        if not n_held or not lost.size:
            return rows, ContactRows.empty(), np.zeros(0, np.int64)
        source = held_index[unique[lost]]
        kept_normal = held.normals[source]
        kept_gap = np.einsum("ij,ij->i", kept_normal, pa[lost] - pb[lost])
        kept = self._make(first[lost], second[lost], s[lost], t[lost], kept_normal, kept_gap,
                          keys[lost])  # fmt: skip
        return rows, kept, source

    def crossing(self, positions, reach: float) -> bool:
        """Whether some surface edges pass through each other at ``positions``: a row of the rule
        (within ``reach``) with a gap below 0."""
        return bool((self.rows(positions, reach)[0].gaps < 0).any())

    def _make(self, first, second, s, t, normal, gap, keys) -> ContactRows:
        e = self.edges.edges
        nodes = np.stack([e[first, 0], e[first, 1], e[second, 0], e[second, 1]], axis=1)
        coefficients = np.stack([1.0 - s, s, -(1.0 - t), -t], axis=1)
        return ContactRows(nodes.astype(np.int64), coefficients, normal, gap,
                           np.asarray(keys, np.int64))  # fmt: skip
