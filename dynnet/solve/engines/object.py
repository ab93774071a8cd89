"""The object engine: the rounds node by node, edge by edge, over the networkx graph.

This is the reference and the teaching view: every signal is computed by an edge object's output
function and stored on the edge, every position by a node's transition function, so any node and
edge can be inspected after any round. It is slow (Python objects);
:mod:`dynnet.solve.engines.vectorized` runs the same formulas on arrays.
"""

from __future__ import annotations

import numpy as np

from dynnet import formulas
from dynnet.collision.base import Correspondences
from dynnet.contact.force import contact_nodes, forces_on_nodes
from dynnet.network import DynamicNetwork, NodeArrays
from dynnet.nodes import ContactPoint


def record_neighbours(network: DynamicNetwork) -> None:
    """Start a round: every node records its neighbours' state as ``chi4`` (section 2.6)."""
    graph, nodes = network.graph, network.nodes
    for node in nodes:
        neighbours = set(graph.predecessors(node.id)) | set(graph.successors(node.id))
        node._snapshot({u: nodes[u]._state() for u in sorted(neighbours)})


def output_signals(network: DynamicNetwork) -> tuple[np.ndarray, int]:
    """Every edge's output function on the state recorded by :func:`record_neighbours`
    (section 2.11), each signal stored on its edge.

    Phase 1, internal signals; phase 2, external signals (which may carry the internal force on
    their source). Returns the total force ``s(v,in) + sum of incoming signals`` on every node
    ``(n, 3)`` and the number of external edges that met an empty ``chi2``. Sums over incoming
    edges are taken in ascending source id.
    """
    graph, nodes = network.graph, network.nodes
    internal_on = np.zeros((len(nodes), 3))
    for node in nodes:
        for source in sorted(graph.predecessors(node.id)):
            edge = graph.edges[source, node.id]["edge"]
            if edge.kind == "internal":
                internal_on[node.id] += edge.output(nodes[source])
    empty_divisions = 0
    total = np.array(network.external_input, dtype=float)
    for node in nodes:
        for source in sorted(graph.predecessors(node.id)):
            edge = graph.edges[source, node.id]["edge"]
            if edge.kind == "external":
                edge.output(nodes[source], internal_on[source])
                empty_divisions += edge.divided_by_empty
            total[node.id] += edge.signal
    return total, empty_divisions


def evaluate(network: DynamicNetwork) -> None:
    """Leave ``network``'s graph as the object engine leaves it after a run: every node's
    ``chi4`` recorded and every edge's signal computed from the committed state (what the
    engines that keep arrays hand the network to do on first access, see
    :meth:`DynamicNetwork._evaluate_on_access`)."""
    record_neighbours(network)
    output_signals(network)


class ObjectEngine:
    """Runs the per-node and per-edge steps of a round on a :class:`DynamicNetwork`.

    The :class:`~dynnet.solve.scheduler.Scheduler` drives it. Every method reads the committed state
    and returns staged arrays; sums over incoming edges are taken in ascending source id, so
    results never depend on the order nodes are visited in.

    Parameters
    ----------
    network : DynamicNetwork
    model : contact model
        From :mod:`dynnet.contact`: decides the external edges and the correction.
    internal_weights : (m,) float, optional
        The factor of every internal edge (default: the paper's ``(1/2)^(Status Status)``).
    """

    name = "object"

    def __init__(self, network: DynamicNetwork, model, internal_weights: np.ndarray | None = None):
        self.network = network
        self.model = model
        network._evaluate_on_access(None)  # a new run: nothing of an earlier one to evaluate
        if internal_weights is not None:
            network._set_internal_weights(internal_weights)
        if network.all_external_edges:  # every 2 N1 N2 edge, with this model's output
            graph, nodes = network.graph, network.nodes
            for u, v in network.external_graph_edges():
                graph.edges[u, v]["edge"] = model.make_edge(nodes[u], nodes[v])
        else:  # left by an earlier run: this model wires its own
            network._forget_external_edges()
        self.correspondences = Correspondences.empty()
        self.contact_forces = np.zeros(0)

    def positions(self) -> np.ndarray:
        return self.network.positions()

    def reset(self) -> None:
        """Every node back at rest with no correspondences (before section 2.10's initial
        state), so a run never inherits the state of an earlier run on the same network."""
        for node in self.network.nodes:
            node._reset()
        self.correspondences = Correspondences.empty()
        self.contact_forces = np.zeros(0)
        self._rewire(self.correspondences)

    def snapshot(self) -> None:
        """Start a round: every node records its neighbours' state as ``chi4`` (section 2.6)."""
        record_neighbours(self.network)

    def forces(self) -> tuple[np.ndarray, int]:
        """Output functions on the state recorded by :meth:`snapshot` (section 2.11).

        Phase 1, internal signals; phase 2, external signals (:func:`output_signals`). Returns
        the total force ``s(v,in) + sum of incoming signals`` on every node ``(n, 3)`` and the
        number of external edges that met an empty ``chi2``.
        """
        total, empty_divisions = output_signals(self.network)
        crease = getattr(self.model, "crease_forces", None)  # the extra rows (contact.creases)
        if crease is not None:
            total += crease(len(self.network.nodes), self.correspondences)
        return total, empty_divisions

    def transition(self, total_force: np.ndarray, alpha: float, mu: float = 0.0) -> np.ndarray:
        """``chi1(t')`` of every node (section 2.9), with heavy-ball momentum ``mu``; staged."""
        return np.array([
            formulas.momentum(node.transition(total_force[node.id], alpha), node.chi1,
                              node.chi1_previous, mu)
            for node in self.network.nodes
        ])  # fmt: skip

    def move_toward(
        self, chi1_prime: np.ndarray, correspondences: Correspondences, weights: np.ndarray
    ) -> np.ndarray:
        """Section 2.9's correction: each penetrating node moves ``weights[row]`` of the way to
        the weighted mean of its corresponding vertices' ``chi1(t')``."""
        result = np.array(chi1_prime, dtype=float)
        nodes = self.network.nodes
        for row, vertex in enumerate(correspondences.vertices.tolist()):
            a, b = correspondences.offsets[row], correspondences.offsets[row + 1]
            target = formulas.correspondence_target(
                chi1_prime, correspondences.targets[a:b], correspondences.weights[a:b]
            )
            result[vertex] = nodes[vertex].corrected(chi1_prime[vertex], weights[row], target)
        return result

    def push(
        self, chi1_prime: np.ndarray, correspondences: Correspondences, change, alpha: float
    ) -> np.ndarray:
        """Move every node from ``chi1(t')`` by one transition under the *change* of the contact
        forces (the converging mode's correction): the contact signals summed on every node
        (:func:`dynnet.contact.force.forces_on_nodes`, the one distribution), then each node of a
        contact applies its own transition function."""
        on = forces_on_nodes(self.network.n_nodes, correspondences, change)
        result = np.array(chi1_prime, dtype=float)
        if not len(correspondences):
            return result
        for i in np.unique(contact_nodes(correspondences)[0]).tolist():
            result[i] = self.network.node(i).transition(on[i], alpha, start=chi1_prime[i])
        return result

    def commit(
        self, chi1: np.ndarray, correspondences: Correspondences, contact_forces, chi3: int
    ) -> None:
        """Write the new state of every node at once, then re-wire the external edges (of a
        network whose nodes are not built yet: hand it the state, written when they are)."""
        if not self.network._built:
            self._show(chi1, correspondences, contact_forces, chi3)
            return
        weights, contact = {}, {}
        for row, v in enumerate(correspondences.vertices.tolist()):
            a, b = correspondences.offsets[row], correspondences.offsets[row + 1]
            weights[v] = dict(zip(correspondences.targets[a:b].tolist(),
                                  correspondences.weights[a:b].tolist(), strict=True))  # fmt: skip
            if correspondences.on_surface:
                contact[v] = ContactPoint(int(correspondences.faces[row]),
                                          correspondences.normals[row].copy(),
                                          float(correspondences.gaps[row]),
                                          float(contact_forces[row]))  # fmt: skip
        for node in self.network.nodes:
            node._commit(chi1[node.id], weights.get(node.id, {}), chi3, contact.get(node.id))
        self.correspondences = correspondences
        self.contact_forces = np.asarray(contact_forces, dtype=float)
        self._rewire(correspondences)

    def _show(self, chi1, correspondences: Correspondences, contact_forces, chi3: int) -> None:
        """:meth:`commit` for a network not built: the state as arrays
        (:class:`~dynnet.network.NodeArrays`), ``chi1_previous`` the positions it replaces."""
        net = self.network
        chi1 = np.array(chi1, dtype=float).reshape(net.n_nodes, 3)
        chi1.setflags(write=False)
        previous = net.rest_positions if net._shown is None else net._shown.chi1
        self.correspondences = correspondences
        self.contact_forces = np.asarray(contact_forces, dtype=float)
        net._show(NodeArrays(chi1, previous, int(chi3), correspondences, self.contact_forces,
                             self.model))  # fmt: skip

    def _rewire(self, correspondences: Correspondences) -> None:
        """Materialise exactly the external edges the contact model needs now (2.4.2)."""
        net = self.network
        if net.all_external_edges:
            return
        graph, nodes = net.graph, net.nodes
        wanted = self.model.edge_pairs(correspondences)
        present = set(net.external_graph_edges())
        graph.remove_edges_from(present - wanted)
        for source, target in sorted(wanted - present):
            edge = self.model.make_edge(nodes[source], nodes[target])
            graph.add_edge(source, target, edge=edge, kind="external")
