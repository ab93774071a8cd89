"""Hypothesis strategies: small random networks and a deterministic detector to drive them."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from dynnet.collision.base import Correspondences, Topology
from dynnet.material import Material


class ProximityDetector:
    """A simple, translation-equivariant ``Cv``: every vertex corresponds to the vertices of other
    objects closer than ``radius`` (all of them, equal weights). For tests, not for physics.

    >>> det = ProximityDetector(0.5)
    >>> topo = Topology(np.array([0, 1]), None, None, np.array([True, True]))
    >>> det(np.array([[0.0, 0, 0], [0.3, 0, 0]]), topo).as_mapping()
    {0: frozenset({1}), 1: frozenset({0})}
    """

    def __init__(self, radius: float):
        self.radius = float(radius)

    def __call__(self, positions: np.ndarray, topology: Topology) -> Correspondences:
        obj = topology.object_index
        candidates = np.flatnonzero(topology.surface)
        tree = cKDTree(positions[candidates])
        rows: dict[int, list[int]] = {}
        for i, near in zip(
            candidates, tree.query_ball_point(positions[candidates], self.radius), strict=True
        ):
            others = [int(candidates[j]) for j in near if obj[candidates[j]] != obj[i]]
            if others:
                rows[int(i)] = others
        return Correspondences.from_mapping(rows)

    def __repr__(self) -> str:
        return f"ProximityDetector({self.radius})"


@dataclass
class NetworkCase:
    """A generated network's arrays, ready for ``DynamicNetwork.from_arrays(**case.arrays)``."""

    rest_positions: np.ndarray
    object_index: np.ndarray
    status: np.ndarray
    internal_edges: np.ndarray
    materials: tuple[Material, ...]
    external_input: np.ndarray
    radius: float

    @property
    def arrays(self) -> dict:
        return {
            "rest_positions": self.rest_positions,
            "object_index": self.object_index,
            "status": self.status,
            "internal_edges": self.internal_edges,
            "materials": self.materials,
            "external_input": self.external_input,
        }

    def detector(self) -> ProximityDetector:
        return ProximityDetector(self.radius)


@st.composite
def small_networks(
    draw,
    min_objects: int = 2,
    max_objects: int = 3,
    max_nodes_per_object: int = 6,
    external_input: bool = True,
) -> NetworkCase:
    """Small networks: 2-3 objects of 2-6 nodes each, positions in a unit-ish box with objects
    overlapping, edges joining each node to its nearest neighbours in the same object, random
    statuses and materials (k in [0.5, 5], h in [-0.5, 0.45]), optional small external input."""
    n_objects = draw(st.integers(min_objects, max_objects))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    sizes = [draw(st.integers(2, max_nodes_per_object)) for _ in range(n_objects)]
    positions, objects, edges = [], [], []
    start = 0
    for obj, size in enumerate(sizes):
        centre = np.array([0.6 * obj, 0.0, 0.0])
        points = centre + rng.uniform(-0.5, 0.5, size=(size, 3))
        positions.append(points)
        objects.append(np.full(size, obj))
        for i in range(size):  # chain plus nearest neighbour: connected, a few cycles
            if i + 1 < size:
                edges.append((start + i, start + i + 1))
            d = np.linalg.norm(points - points[i], axis=1)
            d[i] = np.inf
            j = int(np.argmin(d))
            edges.append((start + min(i, j), start + max(i, j)))
        start += size
    rest = np.concatenate(positions)
    status = rng.integers(0, 2, size=len(rest))
    materials = tuple(
        Material(draw(st.floats(0.5, 5.0)), draw(st.floats(-0.5, 0.45))) for _ in range(n_objects)
    )
    s_in = (
        rng.normal(scale=0.05, size=rest.shape)
        if external_input and draw(st.booleans())
        else (np.zeros_like(rest))
    )
    return NetworkCase(
        rest_positions=rest,
        object_index=np.concatenate(objects),
        status=status,
        internal_edges=np.unique(np.array(edges), axis=0),
        materials=materials,
        external_input=s_in,
        radius=draw(st.floats(0.1, 0.4)),
    )
