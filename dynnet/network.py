"""Sections 2.3-2.5: the dynamic network as a networkx graph of node and edge objects.

The network keeps its constants as arrays; the :class:`~dynnet.nodes.Node` objects and the
networkx graph of every edge are built the first time something asks for them (``net.graph``,
``net.node(i)``, ``net.nodes``, the object engine). An engine that keeps its state as arrays (the
vectorised engine) hands the network its committed state as :class:`NodeArrays`, written into the
nodes and the graph's external edges when they are built, so the state they show is the same
whenever they are built.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from itertools import combinations

import numpy as np

from dynnet import formulas
from dynnet.collision.base import Correspondences, Topology
from dynnet.edges import ExternalEdge, InternalEdge
from dynnet.errors import InputError, InputTypeError, require
from dynnet.inspection import Inspectable, Table, fields
from dynnet.limits import network_bytes, require_memory
from dynnet.material import Material
from dynnet.mesh_checks import require_outward
from dynnet.nodes import ContactPoint, Node

#: refuse to materialise more external edges than this (each is a Python object on the graph)
MAX_MATERIALISED_EXTERNAL_EDGES = 200_000


def _array(value, name: str, dtype, shape: tuple) -> np.ndarray:
    """``value`` as an array of ``dtype`` whose shape matches ``shape`` (None = any length)."""
    try:
        array = np.asarray(value, dtype=dtype)
    except (TypeError, ValueError) as error:
        raise InputError(
            f"{name}: cannot be read as an array of {np.dtype(dtype)}: {error}"
        ) from None
    if dtype is np.int64:
        raw = np.asarray(value)
        require(
            raw.size == 0 or np.issubdtype(raw.dtype, np.integer) or np.array_equal(raw, array),
            name,
            "an array with non-integer entries",
            "must hold integer ids",
        )
    ok = array.ndim == len(shape) and all(
        want is None or got == want for got, want in zip(array.shape, shape, strict=True)
    )
    wanted = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
    require(ok, f"{name}.shape", array.shape, f"must be {wanted}")
    return array


def _chi2_rows(correspondences: Correspondences) -> dict[int, dict[int, float]]:
    """``{vertex: {target: weight}}`` of every row (what a node stores as ``chi2_weights``)."""
    targets = correspondences.targets.tolist()
    weights = correspondences.weights.tolist()
    offsets = correspondences.offsets.tolist()
    return {
        v: dict(zip(targets[a:b], weights[a:b], strict=True))
        for v, a, b in zip(correspondences.vertices.tolist(), offsets[:-1], offsets[1:],
                           strict=True)
    }  # fmt: skip


def _contact_points(correspondences: Correspondences, forces: np.ndarray) -> dict:
    """``{vertex: ContactPoint}`` of every row of surface correspondences (none otherwise),
    ``forces`` the contact force of every row."""
    if not correspondences.on_surface:
        return {}
    faces = correspondences.faces.tolist()
    gaps = correspondences.gaps.tolist()
    forces = np.asarray(forces, dtype=float).tolist()
    normals = correspondences.normals
    return {
        v: ContactPoint(faces[r], normals[r].copy(), gaps[r], forces[r])
        for r, v in enumerate(correspondences.vertices.tolist())
    }


@dataclass(frozen=True, eq=False)
class NodeArrays:
    """The committed state of every node as arrays, as an engine that keeps arrays holds it.

    A network whose nodes and graph are not built yet keeps it and writes it into them when they
    are (:meth:`write`); until then it answers :meth:`DynamicNetwork.positions`,
    :meth:`DynamicNetwork.correspondences` and the results from it.

    Attributes
    ----------
    chi1, chi1_previous : (n, 3) float, read-only
        The committed positions and those of one commit earlier (momentum).
    chi3 : int
        The counter of every node.
    correspondences : Correspondences
        ``chi2`` of every node (with weights, and the contact triangles, normals and gaps).
    contact_forces : (c,) float
        The contact force of every row of ``correspondences``.
    model : contact model or None
        Its ``edge_pairs`` / ``make_edge`` give the graph's external edges (None: no external
        edges, as a new engine leaves the graph before its first commit).
    """

    chi1: np.ndarray
    chi1_previous: np.ndarray
    chi3: int
    correspondences: Correspondences
    contact_forces: np.ndarray
    model: object = None

    def chi2(self) -> dict[int, dict[int, float]]:
        """``{vertex: {target: weight}}`` of the nodes with a non-empty ``chi2``, by id."""
        rows = _chi2_rows(self.correspondences)
        return {v: rows[v] for v in sorted(rows) if rows[v]}

    def contacts(self) -> dict:
        """``{vertex: ContactPoint}`` of the contact vertices."""
        return _contact_points(self.correspondences, self.contact_forces)

    def write(self, nodes: Sequence[Node], graph, all_external_edges: bool) -> None:
        """Write the state into ``nodes`` (at rest, as just built) and materialise the model's
        external edges in ``graph`` (unless all ``2 N1 N2`` are)."""
        rows = _chi2_rows(self.correspondences)
        contacts = self.contacts()
        for node, row, previous in zip(nodes, self.chi1, self.chi1_previous, strict=True):
            node._advance(row, previous, self.chi3)
        for v in sorted(rows.keys() | contacts.keys()):
            nodes[v]._correspond(rows.get(v, {}), contacts.get(v))
        if self.model is None or all_external_edges:
            return
        for source, target in sorted(self.model.edge_pairs(self.correspondences)):
            edge = self.model.make_edge(nodes[source], nodes[target])
            graph.add_edge(source, target, edge=edge, kind="external")


def _is_empty(value) -> bool:
    """True for ``[]``, ``()`` and arrays of size 0 (``np.zeros((0, 2))``)."""
    try:
        return np.size(value) == 0
    except (TypeError, ValueError):  # ragged: not empty, and _array explains what is wrong
        return False


class DynamicNetwork(Inspectable):
    """The network of section 2: one :class:`~dynnet.nodes.Node` per vertex, internal edges
    between vertices of one object, external edges between objects.

    ``net.graph`` is a :class:`networkx.DiGraph`; node ``i`` has the attribute ``"node"`` (the
    :class:`~dynnet.nodes.Node`) and every edge the attribute ``"edge"`` (an
    :class:`~dynnet.edges.InternalEdge` or :class:`~dynnet.edges.ExternalEdge`). An edge
    ``u -> v`` carries a force on ``v``. Internal edges exist in both directions. External edges
    are materialised where ``omega = 1`` (the source is in the target's ``chi2``) and change every
    round; with ``all_external_edges=True`` all ``2 N1 N2`` of them are (small networks only).
    The graph and the node objects are built on first access (``net.graph``, ``net.node(i)``,
    ``net.nodes``): the vectorised engine and the direct solver run on arrays without them, and
    :meth:`positions`, :meth:`correspondences` and the results read the state without them.

    Build it with :meth:`from_arrays` (or ``from_meshes``). Run it with :func:`dynnet.run`.
    """

    def __init__(
        self,
        rest_positions: np.ndarray,
        object_index: np.ndarray,
        status: np.ndarray,
        internal_edges: np.ndarray,
        materials: tuple[Material, ...],
        faces: np.ndarray | None,
        face_object: np.ndarray | None,
        external_input: np.ndarray,
        all_external_edges: bool,
        names: tuple[str, ...],
    ):
        for array in (rest_positions, object_index, status, internal_edges, external_input):
            array.setflags(write=False)
        self.rest_positions = rest_positions
        self.object_index = object_index
        self.status = status
        self.internal_edges = internal_edges
        self.materials = materials
        self.faces = faces
        self.face_object = face_object
        self.external_input = external_input
        self.all_external_edges = all_external_edges
        self.names = names
        #: the :class:`dynnet.meshes.Assembly` the network was built from, if any
        self.assembly = None
        self._mean_edge_length: float | None = None
        #: warnings about its setup found while building it (e.g. by a scenario: a fixed region
        #: that matches no node), repeated in every run's ``warnings``
        #: (:mod:`dynnet.solve.diagnostics`)
        self.setup_warnings: list[str] = []
        surface = np.zeros(len(rest_positions), dtype=bool)
        if faces is None:
            surface[:] = True
        else:
            surface[faces.ravel()] = True
        surface.setflags(write=False)
        self.topology = Topology(object_index, faces, face_object, surface)
        i, j = internal_edges.T
        #: the factor of every row of ``internal_edges`` that the graph's edges carry
        self._weights = np.asarray(formulas.internal_weight(status[i], status[j]), dtype=float)
        self._graph = None  # with _node_list: built by _build on first access
        self._node_list: list[Node] | None = None
        #: the state to write into the nodes when they are built (NodeArrays), or None: at rest
        self._shown: NodeArrays | None = None
        #: what leaves the graph as the object engine would (chi4, the edges' signals) on the
        #: next access of the nodes or the graph, or None (:meth:`_evaluate_on_access`)
        self._pending: Callable[[DynamicNetwork], None] | None = None

    def _build(self) -> None:
        """Make the :class:`~dynnet.nodes.Node` objects and the graph of their edges, with the
        state :meth:`_show` was given."""
        import networkx as nx

        object_index, status = self.object_index, self.status
        K_inv = [m.K_inv for m in self.materials]
        nodes = [
            Node(i, object_index[i], self.rest_positions[i], status[i],
                 K_inv[object_index[i]], self.external_input[i])
            for i in range(len(self.rest_positions))
        ]  # fmt: skip
        graph = nx.DiGraph()
        graph.add_nodes_from(
            (node.id, {"node": node, "object": node.object, "status": node.status})
            for node in nodes
        )
        K = [m.K for m in self.materials]
        i, j = self.internal_edges.T
        graph.add_edges_from(
            edge
            for a, b, w in zip(i.tolist(), j.tolist(), self._weights.tolist(), strict=True)
            for edge in (
                (a, b, {"edge": InternalEdge(nodes[a], nodes[b], K[object_index[a]], w),
                        "kind": "internal"}),
                (b, a, {"edge": InternalEdge(nodes[b], nodes[a], K[object_index[a]], w),
                        "kind": "internal"}),
            )
        )  # fmt: skip
        if self.all_external_edges:
            for a, b in combinations(range(self.n_objects), 2):
                for i in np.flatnonzero(object_index == a):
                    for j in np.flatnonzero(object_index == b):
                        for u, v in ((int(i), int(j)), (int(j), int(i))):
                            edge = ExternalEdge(nodes[u], nodes[v])
                            graph.add_edge(u, v, edge=edge, kind="external")
        self._node_list, self._graph = nodes, graph
        shown, self._shown = self._shown, None
        if shown is not None:
            shown.write(nodes, graph, self.all_external_edges)

    @property
    def graph(self):
        """The :class:`networkx.DiGraph` of the nodes and edges (built on first access), in the
        state the object engine leaves after a run, whichever engine ran (see
        :meth:`_evaluate_on_access`)."""
        if self._graph is None:
            self._build()
        if self._pending is not None:
            self._settle()
        return self._graph

    @property
    def _nodes(self) -> list[Node]:
        if self._node_list is None:
            self._build()
        if self._pending is not None:
            self._settle()
        return self._node_list

    def _evaluate_on_access(self, evaluate: Callable[[DynamicNetwork], None] | None) -> None:
        """Have ``evaluate(network)`` run once, on the next access of the nodes or the graph
        (None: nothing pending). An engine that keeps arrays hands it the object engine's
        evaluation of the final state (:func:`dynnet.solve.engines.object.evaluate`: every node's
        ``chi4``, every edge's signal) at the end of a run, so that ``net.graph`` shows what the
        object engine would show, paid for only by a caller who looks at it."""
        self._pending = evaluate

    def _settle(self) -> None:
        evaluate, self._pending = self._pending, None
        evaluate(self)

    @property
    def _built(self) -> bool:
        return self._graph is not None

    def _show(self, state: NodeArrays) -> None:
        """Keep ``state`` (an engine's committed state) for the nodes and the graph of a network
        not built yet: written into them when they are (a built network's engine writes them
        itself)."""
        self._shown = state

    def _forget_external_edges(self) -> None:
        """Remove the external edges a contact model wired (a new engine wires its own), unless
        all ``2 N1 N2`` are materialised; the nodes keep their state."""
        if self.all_external_edges:
            return
        if self._built:
            self._graph.remove_edges_from(self.external_graph_edges())
        elif self._shown is not None:
            self._shown = dataclasses.replace(self._shown, model=None)

    def _set_internal_weights(self, weights) -> None:
        """Give the internal edges the factors ``weights`` (one per row of ``internal_edges``,
        both directions), as an engine with a mode's weights does."""
        weights = np.asarray(weights, dtype=float).reshape(len(self.internal_edges))
        self._weights = weights
        if self._built:
            graph = self._graph
            for (i, j), w in zip(self.internal_edges.tolist(), weights.tolist(), strict=True):
                graph.edges[i, j]["edge"].weight = w
                graph.edges[j, i]["edge"].weight = w

    # -- construction ----------------------------------------------------------------------------
    @classmethod
    def from_arrays(
        cls,
        rest_positions,
        object_index,
        status,
        internal_edges,
        materials: Material | Sequence[Material],
        faces=None,
        external_input=None,
        *,
        all_external_edges: bool = False,
        names: Sequence[str] | None = None,
    ) -> DynamicNetwork:
        """Build a network from plain arrays (sections 2.3-2.5, 2.8).

        Parameters
        ----------
        rest_positions : (n, 3) float
            ``P`` of every vertex, finite.
        object_index : (n,) int
            The object of every vertex, ``0 .. n_objects - 1``, at least two objects.
        status : (n,) int
            1 mobile, 0 fixed.
        internal_edges : (m, 2) int
            Undirected pairs of vertices of the same object (both directions are added).
        materials : Material or sequence of Material
            One per object (or one for all).
        faces : (f, 3) int, optional
            Surface triangles in node ids, each within one object; needed by inside tests.
        external_input : (n, 3) float, optional
            ``s(v,in)``, e.g. gravity; zero by default.
        all_external_edges : bool
            Materialise all ``2 N1 N2`` external edges instead of only the active ones.
        names : sequence of str, optional
            A name per object.

        Examples
        --------
        >>> net = DynamicNetwork.from_arrays(
        ...     [[0, 0, 0], [1, 0, 0], [0.5, 0, 0], [1.5, 0, 0]], [0, 0, 1, 1], [0, 1, 1, 0],
        ...     [[0, 1], [2, 3]], Material(1.0))
        >>> net
        DynamicNetwork(4 nodes, 2 objects, 2 internal edges, 8 external edges conceptually)
        >>> net.graph.number_of_edges()
        4
        """
        P = _array(rest_positions, "rest_positions", float, (None, 3))
        n = P.shape[0]
        require(bool(np.all(np.isfinite(P))), "rest_positions", "non-finite values",
                "every coordinate must be finite (no NaN or inf)")  # fmt: skip
        obj = _array(object_index, "object_index", np.int64, (n,))
        require(n > 0 and obj.min() >= 0, "object_index", "negative or empty",
                "object ids must be 0, 1, 2, ...")  # fmt: skip
        n_objects = int(obj.max()) + 1
        present = np.bincount(obj, minlength=n_objects) > 0
        require(bool(present.all()), "object_index", f"ids {sorted(set(obj.tolist()))}",
                "object ids must be 0 .. n_objects-1 with every object present")  # fmt: skip
        require(n_objects >= 2, "object_index", f"{n_objects} object",
                "a dynamic network needs at least two objects (section 2.2)")  # fmt: skip
        st = _array(status, "status", np.int64, (n,))
        require(bool(np.isin(st, (0, 1)).all()), "status", sorted(set(st.tolist())),
                "Status must be 0 (fixed) or 1 (mobile) (section 2.5)")  # fmt: skip
        edges = (
            np.zeros((0, 2), np.int64) if _is_empty(internal_edges)
            else _array(internal_edges, "internal_edges", np.int64, (None, 2))
        )  # fmt: skip
        if edges.size:
            require(bool(((edges >= 0) & (edges < n)).all()), "internal_edges",
                    "ids out of range", f"node ids must be in 0 .. {n - 1}")  # fmt: skip
            require(bool((edges[:, 0] != edges[:, 1]).all()), "internal_edges", "a self loop",
                    "an edge joins two different vertices")  # fmt: skip
            cross = obj[edges[:, 0]] != obj[edges[:, 1]]
            require(
                not cross.any(),
                "internal_edges",
                edges[cross][0].tolist() if cross.any() else None,
                "internal edges join vertices of the same object (section 2.4.1)",
            )
            edges = np.unique(np.sort(edges, axis=1), axis=0)
        if isinstance(materials, Material):
            materials = (materials,) * n_objects
        if not isinstance(materials, (list, tuple)):
            raise InputTypeError(f"materials = {materials!r}: must be a dynnet.Material or a "
                                 "sequence of them, one per object")  # fmt: skip
        materials = tuple(materials)
        require(len(materials) == n_objects, "materials", f"{len(materials)} given",
                f"need one Material per object ({n_objects})")  # fmt: skip
        for m in materials:
            if not isinstance(m, Material):
                raise InputTypeError(f"materials: {m!r} is not a dynnet.Material")
        face_object = None
        if faces is not None:
            faces = _array(faces, "faces", np.int64, (None, 3))
            require(bool(((faces >= 0) & (faces < n)).all()), "faces", "ids out of range",
                    f"node ids must be in 0 .. {n - 1}")  # fmt: skip
            face_object = obj[faces[:, 0]]
            mixed = (obj[faces[:, 1]] != face_object) | (obj[faces[:, 2]] != face_object)
            require(not mixed.any(), "faces", "a face spanning two objects",
                    "each triangle's vertices belong to one object")  # fmt: skip
            require_outward(P, faces, face_object, names if names is not None else
                            [f"object{i}" for i in range(n_objects)])  # fmt: skip
            faces.setflags(write=False)
            face_object.setflags(write=False)
        if external_input is None:
            s_in = np.zeros((n, 3))
        else:
            s_in = _array(external_input, "external_input", float, (n, 3))
            require(bool(np.all(np.isfinite(s_in))), "external_input", "non-finite values",
                    "external forces must be finite")  # fmt: skip
        if names is None:
            names = tuple(f"object{i}" for i in range(n_objects))
        names = tuple(str(x) for x in names)
        require(len(names) == n_objects and len(set(names)) == n_objects, "names", names,
                "one distinct name per object")  # fmt: skip
        net_counts = np.bincount(obj)
        conceptual = sum(2 * int(net_counts[a]) * int(net_counts[b])
                         for a, b in combinations(range(n_objects), 2))  # fmt: skip
        if all_external_edges and conceptual > MAX_MATERIALISED_EXTERNAL_EDGES:
            raise InputError(
                f"all_external_edges = True: {conceptual} external edges (2 N1 N2) would be "
                f"materialised, more than {MAX_MATERIALISED_EXTERNAL_EDGES}; leave it False, "
                "which materialises only the active ones and gives identical rounds"
            )
        materialised = conceptual if all_external_edges else 0
        require_memory(
            network_bytes(n, len(edges), materialised),
            f"the network ({n} nodes, {len(edges)} internal edges"
            + (f", {materialised} external edges)" if materialised else ")"),
            "leave all_external_edges False (only the active external edges are materialised; "
            "the rounds are identical)" if materialised else "use coarser meshes or fewer "
            "interior points",
        )  # fmt: skip
        return cls(P, obj, st, edges, materials, faces, face_object, s_in,
                   bool(all_external_edges), names)  # fmt: skip

    @classmethod
    def from_meshes(
        cls,
        bodies,
        edge_rule=None,
        external_input=None,
        *,
        all_external_edges: bool = False,
    ) -> DynamicNetwork:
        """Build a network from :class:`dynnet.meshes.Body` objects (sections 2.3-2.5).

        Nodes are numbered body by body, surface vertices first, then interior points; internal
        edges follow ``edge_rule`` (see :func:`dynnet.meshes.assemble`).

        >>> from dynnet.meshes import Body, subdivided_box
        >>> net = DynamicNetwork.from_meshes([
        ...     Body("a", subdivided_box(1.0, 1), Material(1.0), fixed="all"),
        ...     Body("b", subdivided_box(1.0, 1), Material(2.0), translation=(0, 0, 0.9))])
        >>> net.names, net.n_nodes, len(net.faces)
        (('a', 'b'), 16, 24)
        """
        from dynnet.meshes import assemble

        assembly = assemble(bodies, edge_rule)
        network = cls.from_arrays(
            assembly.rest_positions, assembly.object_index, assembly.status,
            assembly.internal_edges, assembly.materials, faces=assembly.faces,
            external_input=external_input, all_external_edges=all_external_edges,
            names=assembly.names,
        )  # fmt: skip
        network.assembly = assembly
        return network

    # -- access ----------------------------------------------------------------------------------
    def node(self, i: int) -> Node:
        """Node ``i`` with its constants and state (``P``, ``status``, ``chi1`` .. ``chi4``)."""
        return self._nodes[i]

    @property
    def nodes(self) -> tuple[Node, ...]:
        return tuple(self._nodes)

    @property
    def n_nodes(self) -> int:
        return len(self.rest_positions)

    @property
    def n_objects(self) -> int:
        return len(self.materials)

    @property
    def k(self) -> np.ndarray:
        """Stiffness ``k`` of each object."""
        return np.array([m.k for m in self.materials])

    @property
    def h(self) -> np.ndarray:
        """Poisson's ratio ``h`` of each object."""
        return np.array([m.h for m in self.materials])

    def positions(self) -> np.ndarray:
        """Current ``chi1`` of every node, ``(n, 3)``."""
        if self._built:
            return np.array([node.chi1 for node in self._node_list])
        return np.array(self.rest_positions if self._shown is None else self._shown.chi1)

    def _chi2(self) -> tuple[dict[int, Mapping[int, float]], dict[int, ContactPoint]]:
        """``({vertex: {target: weight}}, {vertex: ContactPoint})``: the nodes with a non-empty
        ``chi2`` (by id) and those with a contact point, from the nodes or the state kept for
        them."""
        if self._built:
            nodes = self._node_list
            return ({n.id: n.chi2_weights for n in nodes if n.chi2},
                    {n.id: n.contact for n in nodes if n.contact is not None})  # fmt: skip
        if self._shown is None:
            return {}, {}
        return self._shown.chi2(), self._shown.contacts()

    def _counters(self) -> np.ndarray:
        """``chi3`` of every node, ``(n,)`` int."""
        if self._built:
            return np.array([node.chi3 for node in self._node_list], dtype=np.int64)
        chi3 = 0 if self._shown is None else self._shown.chi3
        return np.full(self.n_nodes, chi3, dtype=np.int64)

    def correspondences(self) -> Correspondences:
        """Current ``chi2`` of every node, with weights (and, in the converging mode, each contact
        vertex's triangle, normal and gap)."""
        rows, contacts = self._chi2()
        chi2 = list(rows.values())
        targets = [np.array(sorted(w)) for w in chi2]
        weights = [np.array([w[t] for t in sorted(w)]) for w in chi2]
        vertices = np.array(list(rows), dtype=np.int64)
        if rows and all(contacts.get(v) is not None and len(w) == 3 for v, w in rows.items()):
            touching = [contacts[v] for v in rows]
            faces = np.array([c.face for c in touching], dtype=np.int64)
            corners = self.faces[faces]  # the triangle's corners in its own order
            barycentric = np.array([[w[int(m)] for m in corner]
                                    for w, corner in zip(chi2, corners, strict=True)])  # fmt: skip
            return Correspondences.on_triangles(
                vertices, corners, barycentric, faces,
                np.array([c.normal for c in touching]), np.array([c.gap for c in touching]),
            )  # fmt: skip
        return Correspondences.from_rows(vertices, targets, weights)

    def internal_weights(self) -> np.ndarray:
        """The factor ``(1/2)^(Status_i Status_j)`` of each row of ``internal_edges``."""
        if not self._built:
            return np.array(self._weights)
        return np.array([self.graph.edges[i, j]["edge"].weight for i, j in self.internal_edges])

    @property
    def external_edges_conceptual(self) -> int:
        """``2 N1 N2`` summed over object pairs: the external edges of section 2.4.2."""
        counts = np.bincount(self.object_index)
        return sum(2 * int(counts[a]) * int(counts[b])
                   for a, b in combinations(range(self.n_objects), 2))  # fmt: skip

    @property
    def active_external_edges(self) -> int:
        """External edges with ``omega = 1``: one per (vertex, corresponding vertex) pair."""
        return sum(len(w) for w in self._chi2()[0].values())

    def mean_edge_length(self) -> float:
        """The length scale of default tolerances: the mean rest length of the surface mesh's
        edges (the sides of the faces), or of the internal edges when there are no faces."""
        if self._mean_edge_length is None:
            self._mean_edge_length = self._rest_edge_mean()
        return self._mean_edge_length

    def _rest_edge_mean(self) -> float:
        if self.faces is not None and len(self.faces):
            f = self.faces
            sides = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
            keys = np.unique(sides[:, 0] * np.int64(self.n_nodes) + sides[:, 1])  # one per edge
            edges = np.stack([keys // self.n_nodes, keys % self.n_nodes], axis=1)
        elif len(self.internal_edges):
            edges = self.internal_edges
        else:
            return 1.0
        a, b = edges.T
        return float(np.linalg.norm(self.rest_positions[a] - self.rest_positions[b], axis=1).mean())

    # -- the dynamic part: external edges follow chi2 ------------------------------------------
    def external_graph_edges(self) -> list[tuple[int, int]]:
        """The external edges materialised in :attr:`graph` now, ``[(source, target), ...]``
        (none, at once, when the graph holds only the internal edges)."""
        if len(self.graph.edges) == 2 * len(self.internal_edges):
            return []
        return [(u, v) for u, v, kind in self.graph.edges(data="kind") if kind == "external"]

    def _tables(self):
        obj, status = self.object_index, self.status
        surface = self.topology.surface
        faces = (
            np.bincount(self.face_object, minlength=self.n_objects)
            if self.faces is not None
            else np.zeros(self.n_objects, dtype=int)
        )
        rows = [
            [
                b,
                name,
                int((obj == b).sum()),
                int((surface & (obj == b)).sum()),
                int(((status == 0) & (obj == b)).sum()),
                int(faces[b]),
                m.k,
                m.h,
            ]
            for b, (name, m) in enumerate(zip(self.names, self.materials, strict=True))
        ]
        summary = fields("DynamicNetwork", [
            ("nodes", self.n_nodes), ("objects", self.n_objects),
            ("internal edges", len(self.internal_edges)),
            ("external edges (conceptual, 2 N1 N2)", self.external_edges_conceptual),
            ("active external edges", self.active_external_edges),
            ("graph edges (materialised)", self._graph_edges()),
        ])  # fmt: skip
        return [summary, Table("objects", ("object", "name", "nodes", "surface", "fixed",
                                           "faces", "k", "h"), rows)]  # fmt: skip

    def _graph_edges(self) -> int:
        """How many edges :attr:`graph` holds, or will hold when built."""
        if self._built:
            return self._graph.number_of_edges()
        if self.all_external_edges:
            external = self.external_edges_conceptual
        elif self._shown is None or self._shown.model is None:
            external = 0
        else:
            external = len(self._shown.model.edge_pairs(self._shown.correspondences))
        return 2 * len(self.internal_edges) + external

    def __repr__(self) -> str:
        return (
            f"DynamicNetwork({self.n_nodes} nodes, {self.n_objects} objects, "
            f"{len(self.internal_edges)} internal edges, "
            f"{self.external_edges_conceptual} external edges conceptually)"
        )
