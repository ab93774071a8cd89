"""The vectorised engine: the paper's rounds on whole arrays (numpy + scipy.sparse).

E. Arbabi, "Dynamic Network: Graphical Deformation of Penetrated Objects", section 2: every vertex
is a node, internal edges join vertices of one object (2.4.1), external edges join a vertex to its
corresponding vertices in the other objects (2.4.2), the output functions of section 2.11 give
every edge's signal, the transition of section 2.9 moves every node by
``Status alpha K_inv (s(v,in) + sum of incoming signals)``, the correction of 2.9/2.10 moves every
penetrating node part of the way to its corresponding vertices, and section 2.12 measures the
depth.

This engine computes exactly what :class:`dynnet.solve.engines.object.ObjectEngine` computes, by
calling the *same* functions of :mod:`dynnet.formulas` (``internal_weight``, ``internal_signal``,
``external_signal``, ``transition``, ``momentum``, ``correspondence_target``, ``correction``,
``penetration_depth``, ``contact_signal``), once per round on arrays instead of once per node or
edge:

* internal edges as ``edge_index`` arrays ``(source, target)`` holding both directions of every
  undirected edge, grouped by object so each group uses its object's ``K`` as a ``(3, 3)`` matrix;
  the forces on the nodes are gathered with a sparse ``(n, 2m)`` incidence matrix built once;
* external edges only where they carry a signal: with the paper's contact, one per pair
  ``(v_n, v_m)`` with ``v_m in chi2(v_n)`` (``omega = 1``), read straight from the current
  :class:`~dynnet.collision.base.Correspondences`; with a contact model
  (:mod:`dynnet.contact`), the model's ``external_forces`` on the same arrays. ``2 N1 N2`` edges
  are never materialised: memory is O(n + internal edges + active contacts).

State is kept as arrays: ``chi1`` ``(n, 3)`` (and last round's, for momentum), ``chi3`` ``(n,)``,
the current ``Correspondences`` (``chi2`` with weights) and the contact forces. ``chi4`` is not
needed: every neighbour value is read from the committed arrays, which are what ``chi4`` would
hold during a round.

The networkx view is kept in step: :meth:`VectorizedEngine.commit` writes every node's
``chi1``/``chi2``/``chi3`` (and contact point) and re-wires only the external edges that changed,
so after every round ``network.node(i)`` and ``network.graph`` show the engine's ``chi1``,
``chi2``, ``chi3`` and contact points. At the end of a run (:meth:`VectorizedEngine.finish`) the
network is handed the rest of what the object engine leaves, computed on the first access of its
nodes or graph by the object engine's own code: every node's ``chi4`` and every edge's signal
from the final state, and the internal edges carry the factors used (``tests/test_graph_state.py``
compares the whole graph with the object engine's). That costs about 0.5-1 ms a round on
the paper's scene (``chi1`` rows are handed to the nodes as read-only views, ``chi2`` rebuilt only
where it changed); ``Node._commit`` on every node would cost ~10 ms, twice the engine's whole
round. While the network's nodes and graph are not built (nothing has asked for them: they are
built on first access), a commit only hands the network its arrays
(:class:`~dynnet.network.NodeArrays`), which it writes into them when they are built.
``tests/test_engine_equivalence.py`` checks round by round that both engines agree, and
``benchmarks/bench_engines.py`` times them.
"""

from __future__ import annotations

import numpy as np

from dynnet import formulas
from dynnet.collision.base import Correspondences
from dynnet.contact.force import contact_nodes, forces_on_nodes
from dynnet.contact.transmitted import TransmittedContact
from dynnet.network import DynamicNetwork, NodeArrays, _chi2_rows, _contact_points
from dynnet.solve.engines.object import evaluate
from dynnet.solve.laplacian import InternalForces


def _read_only(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


def _row_targets(positions: np.ndarray, correspondences: Correspondences) -> np.ndarray:
    """``formulas.correspondence_target`` of every row, ``(c, 3)``.

    Rows are grouped by their length so each group is one rectangular call of the formula
    (``(r, m)`` targets and weights): no padding, memory O(active contacts).

    Parameters
    ----------
    positions : (n, 3) float
        The positions the corresponding vertices are read from.
    correspondences : Correspondences
        ``c`` rows.
    """
    out = np.zeros((len(correspondences), 3))
    if not len(correspondences):
        return out
    counts = correspondences.counts
    starts = correspondences.offsets[:-1]
    for width in np.unique(counts):
        rows = np.flatnonzero(counts == width)
        entries = starts[rows][:, None] + np.arange(width)
        out[rows] = formulas.correspondence_target(
            positions, correspondences.targets[entries], correspondences.weights[entries]
        )
    return out


class VectorizedEngine:
    """Runs the per-node and per-edge steps of a round on arrays (same results as the object
    engine, to rounding).

    The :class:`~dynnet.solve.scheduler.Scheduler` drives it through the same methods as
    :class:`~dynnet.solve.engines.object.ObjectEngine`; every method reads the committed state and
    returns staged arrays.

    Parameters
    ----------
    network : DynamicNetwork
        The engine starts at rest (``chi1 = P``, no correspondences, ``chi3 = 0``);
        :meth:`commit` sets a state, ``Scheduler.initialise`` and ``Scheduler.restore`` do.
    model : contact model, optional
        From :mod:`dynnet.contact`: its ``external_forces`` gives the external signals on every
        node, its ``edge_pairs`` / ``make_edge`` the external edges of the graph view. Without
        one, the paper's contact of section 2.11 (the internal force of ``v_m`` over
        ``#chi2(v_m)``).
    internal_weights : (m,) float, optional
        The factor of every row of ``network.internal_edges`` (default: the paper's
        ``(1/2)^(Status_n Status_m)``, :func:`dynnet.formulas.internal_weight`).

    Attributes
    ----------
    source, target : (2m,) int
        Both directions of every internal edge; the edge ``source -> target`` carries the force on
        ``target``. Sorted by (object, target, source).
    edge_weight : (2m,) float
        The factor of each directed edge (section 2.11).
    chi1 : (n, 3) float
        The committed positions (read-only; replaced, never modified, by :meth:`commit`).
    chi1_previous : (n, 3) float
        ``chi1`` one commit earlier (for momentum).
    chi3 : (n,) int
        The committed update counters.
    correspondences : Correspondences
        The committed ``chi2`` of every node.
    contact_forces : (c,) float
        The contact force of every row of ``correspondences`` (zeros for the paper's contact).

    Examples
    --------
    Node 1 is pulled 0.1 off its rest position and corresponds to node 2 of the other object,
    which does not penetrate itself (``#chi2(2) = 0``: divisor 1, counted once):

    >>> from dynnet import Correspondences, DynamicNetwork, Material
    >>> net = DynamicNetwork.from_arrays(
    ...     [[0, 0, 0], [1, 0, 0], [0.5, 0, 0], [1.5, 0, 0]], [0, 0, 1, 1], [0, 1, 1, 0],
    ...     [[0, 1], [2, 3]], Material(1.0))
    >>> engine = VectorizedEngine(net)
    >>> engine.source, engine.target
    (array([1, 0, 3, 2]), array([0, 1, 2, 3]))
    >>> moved = net.rest_positions + [[0, 0, 0], [0.1, 0, 0], [0, 0, 0], [0, 0, 0]]
    >>> engine.commit(moved, Correspondences.from_mapping({1: [2]}), np.zeros(1), 1)
    >>> force, empty = engine.forces()
    >>> force[:, 0], empty
    (array([ 0.1, -0.1,  0. ,  0. ]), 1)
    >>> net.node(1).chi1, net.node(1).chi2, net.node(1).chi3
    (array([1.1, 0. , 0. ]), frozenset({2}), 1)
    """

    name = "vectorized"

    def __init__(
        self,
        network: DynamicNetwork,
        model=None,
        internal_weights: np.ndarray | None = None,
    ):
        self.network = network
        self.model = TransmittedContact() if model is None else model
        network._evaluate_on_access(None)  # a new run: nothing of an earlier one to evaluate
        n = network.n_nodes
        obj = network.object_index
        status = network.status
        self._P = network.rest_positions
        self._status = status
        self._external_input = network.external_input
        self._internal = InternalForces(network, internal_weights)
        if internal_weights is not None:  # the graph's edges carry the factors used (as the
            network._set_internal_weights(internal_weights)  # object engine's do)
        self.source = self._internal.source
        self.target = self._internal.target
        self.edge_weight = self._internal.edge_weight
        self._node_groups = [
            (np.flatnonzero(obj == o), material.K_inv)
            for o, material in enumerate(network.materials)
        ]
        self._object_K_inv = [material.K_inv for material in network.materials]
        # the committed state: at rest (Scheduler.initialise and Scheduler.restore set it)
        self.chi1 = self.chi1_previous = self._P
        self.chi3 = _read_only(np.zeros(n, dtype=np.int64))
        #: write every commit into the network's nodes and graph (see :meth:`sync`)
        self.live = True
        # the nodes whose chi2 / contact point the last sync wrote; None: not synced yet, so the
        # first sync rewrites every node (an earlier run may have left state in any of them)
        self._shown: dict | None = None
        # as the object engine: the model wires its own external edges
        self.correspondences = Correspondences.empty()
        self._wired = self.correspondences
        self._replace_external_edges()
        self.contact_forces = np.zeros(0)

    # -- state ---------------------------------------------------------------------------------
    def reset(self) -> None:
        """Every node at rest with no correspondences (before section 2.10's initial state), so
        a run never inherits the state of an earlier run on the same network."""
        n = self.network.n_nodes
        self.chi1 = self.chi1_previous = self._P
        self.chi3 = _read_only(np.zeros(n, dtype=np.int64))
        self.correspondences = Correspondences.empty()
        self.contact_forces = _read_only(np.zeros(0))
        if self.live:
            self.sync()

    def positions(self) -> np.ndarray:
        """The committed ``chi1`` of every node, ``(n, 3)`` (a copy)."""
        return np.array(self.chi1)

    def snapshot(self) -> None:
        """Start a round. Nothing to record: the committed arrays are what ``chi4`` would hold
        (section 2.6), and they do not change until :meth:`commit`."""

    # -- section 2.11: output functions --------------------------------------------------------
    def internal_forces(self) -> np.ndarray:
        """The sum of the internal signals on the edges directed toward each node, ``(n, 3)``.

        Each directed edge's signal is ``formulas.internal_signal(K, weight, d_source,
        d_target)`` with ``d = chi1 - P`` (section 2.11), summed by
        :class:`dynnet.solve.laplacian.InternalForces` (the object engine adds the edges' signals
        one by one: equal to rounding).
        """
        return self._internal(self.chi1 - self._P)

    def forces(self) -> tuple[np.ndarray, int]:
        """Output functions of section 2.11 on the committed state.

        Returns
        -------
        total : (n, 3) float
            ``s(v,in) + sum of incoming signals`` (internal and external) on every node.
        empty_chi2_divisions : int
            External edges that met an empty ``chi2`` (with the paper's contact: active edges
            ``v_m -> v_n`` whose source has ``#chi2(v_m) = 0``, divided by 1 instead, as in
            :class:`~dynnet.edges.ExternalEdge`).
        """
        internal_on = self.internal_forces()
        external, empty = self.model.external_forces(
            self.network.n_nodes, self.correspondences, self.contact_forces, internal_on
        )
        return self._external_input + internal_on + external, int(empty)

    # -- section 2.9: transition and correction ------------------------------------------------
    def _transition_from(
        self, start: np.ndarray, nodes: np.ndarray | None, total_force: np.ndarray, alpha
    ) -> np.ndarray:
        """``formulas.transition`` of the nodes ``nodes`` (all when None) from ``start``,
        ``(len(nodes), 3)``; ``start`` and ``total_force`` are full ``(n, 3)`` arrays."""
        if nodes is None:
            staged = np.empty((self.network.n_nodes, 3))
            for group, K_inv in self._node_groups:
                staged[group] = formulas.transition(
                    start[group], self._status[group], alpha, K_inv, total_force[group]
                )
            return staged
        staged = np.empty((len(nodes), 3))
        obj = self.network.object_index[nodes]
        for o, K_inv in enumerate(self._object_K_inv):
            rows = np.flatnonzero(obj == o)
            if rows.size:
                ids = nodes[rows]
                staged[rows] = formulas.transition(
                    start[ids], self._status[ids], alpha, K_inv, total_force[ids]
                )
        return staged

    def transition(
        self, total_force: np.ndarray, alpha: float, mu: float | None = None
    ) -> np.ndarray:
        """``chi1(t')`` of every node, ``(n, 3)``, staged (section 2.9).

        Parameters
        ----------
        total_force : (n, 3) float
            As returned by :meth:`forces`.
        alpha : float
            The step size of this round.
        mu : float, optional
            Heavy-ball momentum: ``formulas.momentum(chi1(t'), chi1, chi1_previous, mu)``.
            None: no momentum term at all (the paper).
        """
        staged = self._transition_from(self.chi1, None, total_force, alpha)
        if mu is None:
            return staged
        return formulas.momentum(staged, self.chi1, self.chi1_previous, mu)

    def move_toward(
        self, chi1_prime: np.ndarray, correspondences: Correspondences, weights: np.ndarray
    ) -> np.ndarray:
        """``chi1(t+1)``, ``(n, 3)``: each penetrating node moves ``weights[row]`` of the way to
        the weighted mean of its corresponding vertices' ``chi1(t')`` (sections 2.9, 2.10).

        Parameters
        ----------
        chi1_prime : (n, 3) float
        correspondences : Correspondences
            ``chi2(t+1)``, ``c`` rows.
        weights : (c,) float
            The share of the depth each row's vertex moves.
        """
        result = np.array(chi1_prime, dtype=float)
        if len(correspondences):
            vertices = correspondences.vertices
            target = _row_targets(result, correspondences)
            result[vertices] = formulas.correction(
                result[vertices], self._status[vertices], np.asarray(weights, float), target
            )
        return result

    def push(
        self, chi1_prime: np.ndarray, correspondences: Correspondences, change, alpha: float
    ) -> np.ndarray:
        """Move the nodes of every contact from ``chi1(t')`` by one transition under the change
        of the contact forces (the force contact model's correction), ``(n, 3)``.

        Each contact row puts ``formulas.contact_signal(coefficient, change, normal)`` on its four
        nodes (vertex ``+1``, triangle corners ``-beta_m``:
        :func:`dynnet.contact.force.distribute`); each touched node then takes
        ``formulas.transition`` from its ``chi1(t')``.

        Parameters
        ----------
        chi1_prime : (n, 3) float
        correspondences : Correspondences
            Surface correspondences (three targets per row, ``normals``), ``c`` rows.
        change : (c,) float
            New minus old contact force of every row.
        alpha : float
        """
        result = np.array(chi1_prime, dtype=float)
        if not len(correspondences):
            return result
        on = forces_on_nodes(self.network.n_nodes, correspondences, np.asarray(change, float))
        touched = np.unique(contact_nodes(correspondences)[0])
        result[touched] = self._transition_from(result, touched, on, alpha)
        return result

    # -- commit --------------------------------------------------------------------------------
    def commit(
        self,
        chi1: np.ndarray,
        correspondences: Correspondences,
        contact_forces: np.ndarray | None,
        chi3: int,
    ) -> None:
        """Make the new state of every node the committed state, at once.

        The arrays become the engine's state. With :attr:`live` (the default) the network's nodes
        and graph are brought up to date too (:meth:`sync`); ``Scheduler.run`` turns that off for
        the rounds and syncs once at the end.

        Parameters
        ----------
        chi1 : (n, 3) float
        correspondences : Correspondences
            ``chi2`` of every node, ``c`` rows.
        contact_forces : (c,) float or None
            The contact force of every row (None: zeros, the paper's contact has none).
        chi3 : int
            The counter of every node.
        """
        n = self.network.n_nodes
        if contact_forces is None:
            contact_forces = np.zeros(len(correspondences))
        self.chi1_previous = self.chi1
        self.chi1 = _read_only(np.array(chi1, dtype=float).reshape(n, 3))
        self.chi3 = _read_only(np.full(n, int(chi3), dtype=np.int64))
        self.correspondences = correspondences
        self.contact_forces = _read_only(np.array(contact_forces, dtype=float).reshape(-1))
        if self.live:
            self.sync()

    def sync(self) -> None:
        """Write the committed state into the network's :class:`~dynnet.nodes.Node` objects and
        re-wire the graph's external edges, so ``network.node(i)`` and ``network.graph`` show it.

        Every node gets its ``chi1`` (a read-only view of the committed array), ``chi1_previous``
        and ``chi3``; only nodes whose ``chi2`` row exists now or existed at the last sync get
        their ``chi2`` and contact point rewritten (every node at the first sync). A network
        whose nodes are not built yet is handed the arrays instead
        (:class:`~dynnet.network.NodeArrays`), written when they are built.
        """
        chi3 = int(self.chi3[0]) if len(self.chi3) else 0
        if not self.network._built:
            self.network._show(NodeArrays(self.chi1, self.chi1_previous, chi3,
                                          self.correspondences, self.contact_forces,
                                          self.model))  # fmt: skip
            self._shown, self._wired = None, self.correspondences  # as the graph will be built
            return
        nodes = self.network._nodes
        for node, row, previous in zip(nodes, self.chi1, self.chi1_previous, strict=True):
            node._advance(row, previous, chi3)
        corr = self.correspondences
        rows = _chi2_rows(corr)
        contacts = _contact_points(corr, self.contact_forces)
        if self._shown is None:  # the first sync: every node; this engine never builds chi4
            for node in nodes:
                node._snapshot({})
            written = range(len(nodes))
        else:
            written = sorted(self._shown.keys() | rows.keys())
        for v in written:
            nodes[v]._correspond(rows.get(v, {}), contacts.get(v))
        self._shown = rows
        self._rewire(self._wired, corr)
        self._wired = corr

    def finish(self) -> None:
        """The end of a run: :meth:`sync`, then leave the rest of what the object engine leaves
        to the first access of ``network.graph`` or its nodes: every node's ``chi4`` and every
        edge's signal, computed from the final state by the object engine's own code
        (:func:`dynnet.solve.engines.object.evaluate`). The rounds never pay for it."""
        self.sync()
        self.network._evaluate_on_access(evaluate)

    def _replace_external_edges(self) -> None:
        """Give the graph the model's external edges (as the object engine does): all ``2 N1 N2``
        with the model's output function, or none (the model wires its own each commit)."""
        net, model = self.network, self.model
        if not net.all_external_edges:
            net._forget_external_edges()
            return
        graph, nodes = net.graph, net.nodes
        for u, v in net.external_graph_edges():
            graph.edges[u, v]["edge"] = model.make_edge(nodes[u], nodes[v])

    def _rewire(self, old: Correspondences, new: Correspondences) -> None:
        """Materialise the external edges ``new`` needs in ``network.graph``, touching only the
        edges that changed (nothing when all ``2 N1 N2`` are materialised)."""
        net = self.network
        if net.all_external_edges:
            return
        before, after = self.model.edge_pairs(old), self.model.edge_pairs(new)
        graph = net.graph
        graph.remove_edges_from([e for e in before - after if graph.has_edge(*e)])
        nodes = net.nodes
        for source, target in sorted(after - before):
            edge = self.model.make_edge(nodes[source], nodes[target])
            graph.add_edge(source, target, edge=edge, kind="external")
