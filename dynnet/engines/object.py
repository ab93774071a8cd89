"""The object engine: the paper's rounds node by node, edge by edge, over the networkx graph.

This is the reference and the teaching view: every signal is computed by an edge object's output
function and stored on the edge, every position by a node's transition function, so any node and
edge can be inspected after any round. It is slow (Python objects); :mod:`dynnet.engines.vectorized`
runs the same formulas on arrays.
"""

from __future__ import annotations

import numpy as np

from dynnet import formulas
from dynnet.collision.base import Correspondences
from dynnet.network import DynamicNetwork
from dynnet.nodes import NeighbourState


class ObjectEngine:
    """Runs the per-node and per-edge steps of a round on a :class:`DynamicNetwork`.

    The :class:`~dynnet.scheduler.Scheduler` drives it; all methods read the committed state and
    return staged arrays, so results never depend on the order nodes are visited in (sums over
    incoming edges are taken in ascending source id).
    """

    name = "object"

    def __init__(self, network: DynamicNetwork):
        self.network = network

    def positions(self) -> np.ndarray:
        return self.network.positions()

    def snapshot(self) -> None:
        """Start a round: every node records its neighbours' ``(chi1, chi2)`` as ``chi4`` (2.6)."""
        graph, nodes = self.network.graph, self.network.nodes
        for node in nodes:
            neighbours = set(graph.predecessors(node.id)) | set(graph.successors(node.id))
            node._snapshot({u: NeighbourState(nodes[u].chi1, nodes[u].chi2)
                            for u in sorted(neighbours)})  # fmt: skip

    def forces(self) -> tuple[np.ndarray, int]:
        """Output functions of section 2.11 on the state recorded by :meth:`snapshot`.

        Returns the total force ``s(v,in) + sum of incoming signals`` on every node ``(n, 3)`` and
        the number of external edges whose source had an empty ``chi2``.
        """
        net, graph = self.network, self.network.graph
        nodes = net.nodes
        # phase 1: internal signals; phase 2: external signals, which carry the internal force
        # acting on their source (2.11)
        internal_on = np.zeros((len(nodes), 3))
        for node in nodes:
            for source in sorted(graph.predecessors(node.id)):
                edge = graph.edges[source, node.id]["edge"]
                if edge.kind == "internal":
                    internal_on[node.id] += edge.output(nodes[source])
        empty_divisions = 0
        total = np.array(net.external_input, dtype=float)
        for node in nodes:
            for source in sorted(graph.predecessors(node.id)):
                edge = graph.edges[source, node.id]["edge"]
                if edge.kind == "external":
                    edge.output(nodes[source], internal_on[source])
                    empty_divisions += edge.divided_by_empty
                total[node.id] += edge.signal
        return total, empty_divisions

    def transition(self, total_force: np.ndarray, alpha: float) -> np.ndarray:
        """``chi1(t')`` of every node (section 2.9), staged, not committed."""
        return np.array(
            [node.transition(total_force[node.id], alpha) for node in self.network.nodes]
        )

    def correct(
        self, chi1_prime: np.ndarray, correspondences: Correspondences, weights: np.ndarray
    ) -> np.ndarray:
        """``chi1(t+1)``: each penetrating node moves ``weights[row]`` of the way to the mean of
        its corresponding vertices' ``chi1(t')`` (sections 2.9, 2.10)."""
        result = np.array(chi1_prime, dtype=float)
        nodes = self.network.nodes
        for row, vertex in enumerate(correspondences.vertices):
            a, b = correspondences.offsets[row], correspondences.offsets[row + 1]
            target = formulas.correspondence_target(
                chi1_prime, correspondences.targets[a:b], correspondences.weights[a:b]
            )
            result[vertex] = nodes[vertex].corrected(chi1_prime[vertex], weights[row], target)
        return result

    def depths(self) -> np.ndarray:
        """The depth vector of section 2.12 of every node; zero where ``chi2`` is empty.

        A node reads its corresponding vertices' ``chi1`` from its ``chi4`` (the active external
        edge ``w -> v`` makes every ``w`` in ``chi2(v)`` a neighbour), so call :meth:`snapshot`
        first."""
        depth = np.zeros((self.network.n_nodes, 3))
        for node in self.network.nodes:
            if node.chi2:
                targets = sorted(node.chi2)
                target = formulas.correspondence_target(
                    np.array([node.chi4[t].chi1 for t in targets]),
                    np.arange(len(targets)),
                    np.array([node.chi2_weights[t] for t in targets]),
                )
                depth[node.id] = formulas.penetration_depth(node.chi1, target)
        return depth

    def commit(self, chi1: np.ndarray, correspondences: Correspondences, chi3: int) -> None:
        """Write the new state of every node at once, then re-wire the external edges."""
        weights = {
            int(v): dict(zip(correspondences.targets[a:b].tolist(),
                             correspondences.weights[a:b].tolist(), strict=True))
            for v, a, b in zip(correspondences.vertices, correspondences.offsets[:-1],
                               correspondences.offsets[1:], strict=True)
        }  # fmt: skip
        for node in self.network.nodes:
            node._commit(chi1[node.id], weights.get(node.id, {}), chi3)
        self.network._update_external_edges()
