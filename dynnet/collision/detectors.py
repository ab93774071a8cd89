"""Collision detectors: the paper's ``CollisionDetection()`` (section 2.2) for triangle meshes.

A detector is called as ``detector(positions, topology)`` and returns the
:class:`~dynnet.collision.base.Correspondences` of that configuration (the ``Cv`` of section 2.2,
stored as ``chi2`` of section 2.6). Rules shared by every detector here:

* Only surface nodes (``topology.surface``) penetrate or correspond; interior points never do
  (the paper leaves this open; paper-findings item 10).
* A surface vertex of object ``A`` *penetrates* object ``B != A`` when it is inside ``B``'s current
  surface: the faces of ``B`` at the current positions, winding number > 1/2
  (:func:`dynnet.collision.geometry.inside`, culled to ``B``'s bounding box first; by default
  the exact ray-crossing count when ``B``'s faces are closed, else the winding number).
* The *penetrating vertices of* ``B`` *towards* ``A`` are ``B``'s surface vertices inside ``A``:
  the other side of the same overlap. A vertex of ``A`` inside ``B`` corresponds to some of them.
* With three or more objects a vertex inside several objects gets correspondences in each; its
  row is the union of the targets found in every object it is inside, with equal weights
  ``1 / #chi2`` over all of them (the paper's mean, section 2.9), so the weights sum to 1.
* Every answer is validated against the topology; the result is deterministic (rows sorted by
  vertex, targets sorted).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from dynnet.collision import geometry
from dynnet.collision.base import Correspondences, Topology
from dynnet.errors import DetectorError, require

__all__ = ["NearestVertexDetector", "RadialDetector", "TIE_RTOL"]

#: Candidates whose distance (or angle) is within this relative tolerance of the smallest are
#: ties: all of them are corresponding vertices.
TIE_RTOL = 1e-9


class _Layout:
    """What a detector derives from a topology once: per object, its faces and surface nodes."""

    def __init__(self, topology: Topology):
        if topology.faces is None or topology.face_object is None or len(topology.faces) == 0:
            raise DetectorError(
                "topology has no faces: this detector tests vertices against each object's "
                "surface triangles; build the network with faces=... (from_arrays) or from meshes"
            )
        faces = np.asarray(topology.faces, dtype=np.int64)
        face_object = np.asarray(topology.face_object, dtype=np.int64)
        objects = np.asarray(topology.object_index, dtype=np.int64)
        surface = np.asarray(topology.surface, dtype=bool)
        self.n_nodes = topology.n_nodes
        self.n_objects = topology.n_objects
        self.faces = []  # per object, in node ids
        self.mesh_nodes = []  # per object, the nodes its faces use
        self.local_faces = []  # per object, faces renumbered into mesh_nodes
        self.closed = []  # per object, whether its faces form a closed surface
        self.surface_nodes = []
        for obj in range(self.n_objects):
            own = faces[face_object == obj]
            if own.shape[0] == 0:
                raise DetectorError(
                    f"object {obj} has no faces: every object needs its surface triangles so "
                    "that the other objects' vertices can be tested against it"
                )
            self.faces.append(own)
            used = np.unique(own)
            self.mesh_nodes.append(used)
            self.local_faces.append(np.searchsorted(used, own).astype(np.int64))
            self.closed.append(geometry.is_closed(own))
            self.surface_nodes.append(np.flatnonzero(surface & (objects == obj)))
        # Surface nodes of every object but obj: the points tested against obj's surface.
        self.others = [
            np.concatenate([self.surface_nodes[o] for o in range(self.n_objects) if o != obj])
            for obj in range(self.n_objects)
        ]


class _MeshDetector:
    """Shared part of the detectors below: the inside tests and assembling the rows."""

    #: the rows are valid ``Cv`` by construction (tests/test_detectors.py checks them with
    #: ``Correspondences.validate``), so the scheduler does not validate them again each round
    certified = True

    def __init__(self, backend: str = "auto", cull: bool = True):
        require(
            backend == "auto" or backend in geometry.INSIDE_BACKENDS,
            "backend",
            backend,
            f"use 'auto' or one of {geometry.INSIDE_BACKENDS}",
        )
        require(isinstance(cull, (bool, np.bool_)), "cull", cull, "must be True or False")
        self.backend = backend
        self.cull = bool(cull)
        self._topology: Topology | None = None
        self._layout: _Layout | None = None

    def layout(self, topology: Topology) -> _Layout:
        """The per-object arrays of ``topology`` (cached for the last topology seen)."""
        if self._topology is not topology:
            self._layout = _Layout(topology)
            self._topology = topology
        return self._layout

    def penetrating(
        self, positions: np.ndarray, topology: Topology
    ) -> dict[tuple[int, int], np.ndarray]:
        """``{(a, b): surface nodes of object a inside object b}`` for every pair ``a != b``.

        Pairs with no penetrating node are left out.
        """
        layout = self.layout(topology)
        objects = np.asarray(topology.object_index)
        found = {}
        for b in range(layout.n_objects):
            backend = geometry.resolve_backend(self.backend, closed=layout.closed[b])
            nodes = layout.others[b]
            hit = geometry.inside_compact(
                positions[nodes],
                positions[layout.mesh_nodes[b]],
                layout.local_faces[b],
                backend,
                self.cull,
            )
            nodes = nodes[hit]
            for a in np.unique(objects[nodes]):
                found[(int(a), b)] = nodes[objects[nodes] == a]
        return found

    def __call__(self, positions, topology: Topology) -> Correspondences:
        positions = topology.check_positions(positions)
        layout = self.layout(topology)
        found = self.penetrating(positions, topology)
        vertex_parts, target_parts = [], []
        for (a, b), nodes in found.items():
            rows, targets = self.correspond(positions, layout, nodes, a, b, found.get((b, a)))
            vertex_parts.append(nodes[rows])
            target_parts.append(targets)
        result = _rows(layout.n_nodes, vertex_parts, target_parts)
        result.validate(topology)
        return result

    def correspond(self, positions, layout, nodes, a, b, opposite):  # pragma: no cover
        raise NotImplementedError


def _rows(n_nodes: int, vertex_parts, target_parts) -> Correspondences:
    """Correspondences from flat (vertex, target) pairs: union per vertex, equal weights."""
    if not vertex_parts:
        return Correspondences.empty()
    key = np.unique(
        np.concatenate(vertex_parts).astype(np.int64) * n_nodes
        + np.concatenate(target_parts).astype(np.int64)
    )
    vertex, target = np.divmod(key, n_nodes)
    vertices, counts = np.unique(vertex, return_counts=True)
    offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    weights = np.repeat(1.0 / counts, counts)
    return Correspondences(vertices, offsets, target, weights)


def _nearest_with_ties(
    queries: np.ndarray, candidates: np.ndarray, atol: float
) -> tuple[np.ndarray, np.ndarray]:
    """Flat pairs ``(query row, candidate index)``: each query's nearest candidates.

    Ties: every candidate within ``d_min (1 + TIE_RTOL) + atol`` of the query (unordered).
    """
    tree = cKDTree(candidates, balanced_tree=False, compact_nodes=False)
    k = min(2, candidates.shape[0])
    dist, ids = tree.query(queries, k=k)
    dist, ids = dist.reshape(-1, k), ids.reshape(-1, k)
    reach = dist[:, 0] * (1.0 + TIE_RTOL) + atol
    within = dist <= reach[:, None]
    rows, cols = np.nonzero(within)
    picked = ids[rows, cols]
    crowded = np.flatnonzero(within[:, -1]) if k < candidates.shape[0] else np.zeros(0, int)
    if crowded.size:  # k or more ties: take all of them
        balls = tree.query_ball_point(queries[crowded], reach[crowded])
        keep = ~np.isin(rows, crowded)
        lengths = np.array([len(x) for x in balls], dtype=np.int64)
        rows = np.concatenate([rows[keep], np.repeat(crowded, lengths)])
        picked = np.concatenate([picked[keep], np.concatenate([np.asarray(x, int) for x in balls])])
    return rows, picked.astype(np.int64)


def _scale(positions: np.ndarray) -> float:
    return float(np.ptp(positions, axis=0).max()) or 1.0


class RadialDetector(_MeshDetector):
    """The paper's detector (section 3): correspondence in the radial direction from a centre.

    "The corresponding vertices of each penetrating vertex were in fact the closest vertices to it
    in the radial direction (from the center of sphere)." A surface vertex ``v`` of object ``A``
    penetrates object ``B`` when it is inside ``B``'s current surface; its corresponding vertices
    are the penetrating surface vertices of ``B`` (those inside ``A``) whose direction from
    ``centre`` makes the smallest angle with ``v``'s direction from ``centre``.

    Parameters
    ----------
    centre : (3,) float
        A fixed point; the paper used the sphere's centre.
    backend : {"auto", "crossings", "igl", "embree", "numpy"}
        Inside test (:func:`dynnet.collision.geometry.inside`).
    cull : bool
        Skip the inside test for points outside the other object's bounding box.

    Notes
    -----
    * Literal reading: when ``B`` has no vertex inside ``A``, ``v`` gets no corresponding vertex
      from ``B`` (an empty ``Cv``), even though it penetrates. :class:`NearestVertexDetector`
      falls back to ``B``'s nearest surface vertices instead.
    * Angles are compared as chords ``|u_v - u_w|`` between unit directions (a monotone function
      of the angle, exact for small angles); ties within a relative :data:`TIE_RTOL` (plus
      ``1e-12`` absolute) are all included. A node exactly at ``centre`` has no direction: every
      candidate ties for it.
    * A vertex inside several objects corresponds to vertices in each, equal weights over all.

    Examples
    --------
    Two unit cubes; one corner of each lies inside the other:

    >>> import trimesh
    >>> a = trimesh.creation.box()
    >>> b = trimesh.creation.box(transform=trimesh.transformations.translation_matrix(
    ...     [0.2, 0.1, 0.8]))
    >>> positions = np.vstack([a.vertices, b.vertices])
    >>> topology = Topology(np.repeat([0, 1], 8), np.vstack([a.faces, b.faces + 8]),
    ...                     np.repeat([0, 1], 12), np.ones(16, bool))
    >>> RadialDetector(centre=(0, 0, 0))(positions, topology).as_mapping()
    {7: frozenset({8}), 8: frozenset({7})}
    """

    def __init__(self, centre, backend: str = "auto", cull: bool = True):
        super().__init__(backend, cull)
        centre = np.asarray(centre, dtype=float)
        require(
            centre.shape == (3,) and bool(np.isfinite(centre).all()),
            "centre",
            centre.tolist() if centre.size <= 6 else centre.shape,
            "centre must be a finite (3,) point",
        )
        self.centre = centre

    def _directions(self, points: np.ndarray) -> np.ndarray:
        offset = points - self.centre
        length = np.linalg.norm(offset, axis=1, keepdims=True)
        return np.divide(offset, length, out=np.zeros_like(offset), where=length > 0)

    def correspond(self, positions, layout, nodes, a, b, opposite):
        if opposite is None or opposite.size == 0:
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
        rows, cols = _nearest_with_ties(
            self._directions(positions[nodes]), self._directions(positions[opposite]), 1e-12
        )
        return rows, opposite[cols]

    def __repr__(self) -> str:
        return f"RadialDetector(centre={self.centre.tolist()}, backend={self.backend!r})"


class NearestVertexDetector(_MeshDetector):
    """The general detector (section 2.2): the nearest penetrating vertices of the other object.

    Section 2.2: "For each penetrating vertex in object 1, there is at least one corresponding
    penetrating vertex in object 2 which has the shortest distance to it." A surface vertex ``v``
    of object ``A`` penetrates object ``B`` when it is inside ``B``'s current surface; its
    corresponding vertices are the surface vertices of ``B`` inside ``A`` nearest to it
    (Euclidean; a KD-tree).

    Parameters
    ----------
    backend : {"auto", "crossings", "igl", "embree", "numpy"}
        Inside test (:func:`dynnet.collision.geometry.inside`).
    cull : bool
        Skip the inside test for points outside the other object's bounding box.

    Notes
    -----
    * Fallback: when no vertex of ``B`` is inside ``A``, ``v`` corresponds to ``B``'s nearest
      surface vertices instead. Without it a vertex poking through one face of a coarse object
      (whose own vertices all stay outside) would get an empty ``Cv`` and never be pushed out.
    * Ties within a relative :data:`TIE_RTOL` (plus ``1e-12`` of the scene's size) are all
      included.
    * A vertex inside several objects corresponds to vertices in each, equal weights over all.

    Examples
    --------
    A small cube's bottom pokes through the middle of a big cube's top face: none of the big
    cube's vertices is inside the small one, so each of the small cube's four bottom corners
    (nodes 8, 10, 12, 14) falls back to the big cube's nearest corner:

    >>> import trimesh
    >>> big = trimesh.creation.box(extents=(4, 4, 4))
    >>> small = trimesh.creation.box(transform=trimesh.transformations.translation_matrix(
    ...     [0.0, 0.0, 2.4]))
    >>> positions = np.vstack([big.vertices, small.vertices])
    >>> topology = Topology(np.repeat([0, 1], 8), np.vstack([big.faces, small.faces + 8]),
    ...                     np.repeat([0, 1], 12), np.ones(16, bool))
    >>> cv = NearestVertexDetector()(positions, topology)
    >>> {v: sorted(t) for v, t in cv.as_mapping().items()}
    {8: [1], 10: [3], 12: [5], 14: [7]}
    """

    def correspond(self, positions, layout, nodes, a, b, opposite):
        candidates = opposite if opposite is not None and opposite.size else layout.surface_nodes[b]
        rows, cols = _nearest_with_ties(
            positions[nodes], positions[candidates], 1e-12 * _scale(positions)
        )
        return rows, candidates[cols]

    def __repr__(self) -> str:
        return f"NearestVertexDetector(backend={self.backend!r})"
