"""Every engine leaves ``net.graph`` as the object engine leaves it.

After a run, the object engine's graph holds the final state: every node's ``chi1``,
``chi1_previous``, ``chi2`` with weights, ``chi3``, contact point and ``chi4`` (its neighbours'
state, recorded by the last evaluation), every internal edge's factor and last signal, and the
external edges of the final correspondences with their last signals (all from the final state:
the last round evaluates it, then stops). The vectorised engine keeps arrays; at the end of a run
it hands the network the object engine's own evaluation of the final state, done on the first
access of the graph (:meth:`dynnet.network.DynamicNetwork._evaluate_on_access`). The direct
solver runs no rounds: its graph holds its final state, with ``chi4`` and the signals computed
from the final positions and contact forces, and ``chi1_previous = P``.

The property test compares the whole graph (every node attribute, every edge and every edge
attribute) between the two round engines after 1, 3 and the last round (runs limited to 1, 3
and :data:`LAST` rounds), on generated scenes, in both modes and with every option of
:data:`dynnet.solve.modes.OPTIONS` switched alone (:func:`variants`).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import dynnet
from dynnet import DynamicNetwork, Material, formulas
from dynnet.contact.force import ForceEdge, forces_on_nodes
from dynnet.edges import ExternalEdge, InternalEdge
from dynnet.errors import InputError
from dynnet.files.results import state_arrays
from dynnet.meshes import Body, subdivided_box
from dynnet.solve.measures import default_detector
from dynnet.solve.modes import MODES, OPTIONS, resolve

#: the round limit of the "last round" runs (most end earlier: converged or stalled)
LAST = 15
RTOL = 1e-9
ATOL = 1e-9


def variants() -> list[tuple[str, dict]]:
    """Each mode with its own options, then with each other value of each option alone (a
    number: 0.05, and "auto" where allowed), where the mode accepts it."""
    out = []
    for mode in MODES:
        out.append((mode, {}))
        for name, allowed in OPTIONS.items():
            kinds = allowed if isinstance(allowed, tuple) else (allowed,)
            values = [k for k in kinds if isinstance(k, str)] + ([0.05] if float in kinds else [])
            for value in values:
                if MODES[mode][name] == value:
                    continue
                try:
                    resolve(mode, {name: value})
                except InputError:  # e.g. a margin without the force contact
                    continue
                out.append((mode, {name: value}))
    return out


def boxes(seed: int, divisions: int, rigid: bool) -> list[Body]:
    """Two unit boxes, the upper one pushed into the lower one, shifted sideways by generic
    amounts (no vertex exactly over a triangle edge or equidistant from two vertices, where
    rounding would decide the detection); the far halves fixed, or the lower box rigid."""
    rng = np.random.default_rng(seed)
    offset = rng.uniform(0.05, 0.3, size=2)
    overlap = float(rng.uniform(0.05, 0.2))
    k, h = float(rng.uniform(0.3, 3.0)), float(rng.uniform(-0.5, 0.4))
    top = 1.0 - overlap
    return [
        Body("lower", subdivided_box(1.0, divisions), Material(1.0, h),
             fixed="all" if rigid else "z <= -0.25"),
        Body("upper", subdivided_box(1.0, divisions), Material(k, h), fixed=f"z >= {top + 0.25}",
             translation=(offset[0], offset[1], top)),
    ]  # fmt: skip


class Snapped:
    """The mode's own detector, given the positions on a binary grid of ``2^-30`` (1e-9 of the
    scene): the engines' positions differ by rounding (1e-16), and where a detection is a tie
    (the paper's correction moves a mutually penetrating pair onto one point; a corrected vertex
    lands on the surface, gap 0) rounding alone would decide it differently for each engine. On
    the grid both engines see the same positions, so the graphs are compared, not the ties."""

    GRID = 2.0**30

    def __init__(self, detector):
        self.detector = detector
        self.wants_previous = getattr(detector, "wants_previous", False)

    def __call__(self, positions, topology, **previous):
        return self.detector(np.round(positions * self.GRID) / self.GRID, topology, **previous)


def run(bodies, engine: str, mode: str, options: dict, alpha: float, rounds: int,
        all_external: bool = False):  # fmt: skip
    """A fresh network of ``bodies`` run with ``engine`` and the mode's detector
    (:class:`Snapped`); the network and the result."""
    network = DynamicNetwork.from_meshes(bodies, all_external_edges=all_external)
    detector = Snapped(default_detector(resolve(mode, options), network.mean_edge_length()))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # setup and stability warnings: not what is compared
        result = dynnet.run(network, detector, mode=mode, options=options, alpha=alpha,
                            engine=engine, max_rounds=rounds)  # fmt: skip
    return network, result


def close(a, b, scale: float, what: str) -> None:
    np.testing.assert_allclose(np.asarray(b, float), np.asarray(a, float), rtol=RTOL,
                               atol=ATOL * scale, err_msg=what)  # fmt: skip


def assert_same_contact(a, b, length: float, force: float, what: str) -> None:
    assert (a is None) == (b is None), what
    if a is not None:
        assert a.face == b.face, what
        close(a.normal, b.normal, 1.0, what + " normal")
        close(a.gap, b.gap, length, what + " gap")
        close(a.force, b.force, force, what + " force")


def assert_same_weights(a, b, what: str) -> None:
    assert a.keys() == b.keys(), what
    for key in a:
        close(a[key], b[key], 1.0, f"{what} [{key}]")


def assert_same_graph(one: DynamicNetwork, other: DynamicNetwork, length: float, force: float):
    """Every node, every node attribute (``chi4`` entry by entry), every edge and every edge
    attribute equal: exactly for ids, kinds, types and sets, to rounding for numbers."""
    a, b = one.graph, other.graph
    assert sorted(a.nodes) == sorted(b.nodes)
    assert set(a.edges) == set(b.edges)
    for i in a.nodes:
        data_a, data_b = a.nodes[i], b.nodes[i]
        assert data_a.keys() == data_b.keys() and data_a["object"] == data_b["object"]
        assert data_a["status"] == data_b["status"]
        x, y = data_a["node"], data_b["node"]
        what = f"node {i}"
        assert (x.id, x.object, x.status, x.chi3) == (y.id, y.object, y.status, y.chi3), what
        for name in ("P", "external_input", "K_inv"):
            np.testing.assert_array_equal(getattr(x, name), getattr(y, name), err_msg=what)
        close(x.chi1, y.chi1, length, what + " chi1")
        close(x.chi1_previous, y.chi1_previous, length, what + " chi1_previous")
        assert x.chi2 == y.chi2, what
        assert_same_weights(x.chi2_weights, y.chi2_weights, what + " chi2_weights")
        assert_same_contact(x.contact, y.contact, length, force, what + " contact")
        assert x.chi4.keys() == y.chi4.keys(), what + " chi4"
        for u in x.chi4:
            s, t = x.chi4[u], y.chi4[u]
            close(s.chi1, t.chi1, length, f"{what} chi4[{u}].chi1")
            assert s.chi2 == t.chi2, f"{what} chi4[{u}].chi2"
            assert_same_weights(s.chi2_weights, t.chi2_weights, f"{what} chi4[{u}] weights")
            assert_same_contact(s.contact, t.contact, length, force, f"{what} chi4[{u}]")
    for u, v in a.edges:
        data_a, data_b = a.edges[u, v], b.edges[u, v]
        assert data_a.keys() == data_b.keys() and data_a["kind"] == data_b["kind"], (u, v)
        x, y = data_a["edge"], data_b["edge"]
        assert type(x) is type(y), (u, v)
        for name in type(x).__slots__:
            p, q = getattr(x, name), getattr(y, name)
            what = f"edge {u} -> {v} .{name}"
            if isinstance(p, (str, bool, int)) and not isinstance(p, float):
                assert p == q, what
            else:
                close(p, q, force if name == "signal" else 1.0, what)


@pytest.mark.parametrize(("mode", "options"), variants(), ids=lambda v: str(v))
@settings(max_examples=2, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**32 - 1), divisions=st.integers(1, 2), rigid=st.booleans(),
       all_external=st.booleans(), alpha=st.floats(0.02, 0.12))  # fmt: skip
def test_the_vectorised_engine_leaves_the_object_engines_graph(
    mode, options, seed, divisions, rigid, all_external, alpha
):
    """Invariant: after a run limited to 1, 3 or :data:`LAST` rounds, the vectorised engine's
    network graph equals the object engine's (every node attribute including ``chi4``, every edge
    with its factor and last signal, the external edges of the final correspondences), and
    ``state.npz``'s arrays agree (the internal edges' factors are those used)."""
    bodies = boxes(seed, divisions, rigid)
    force = max(float(np.abs(b.material.K).max()) for b in bodies)  # the force scale: K d, d ~ 1
    for rounds in (1, 3, LAST):
        reference, first = run(bodies, "object", mode, options, alpha, rounds, all_external)
        network, second = run(bodies, "vectorized", mode, options, alpha, rounds, all_external)
        assert (second.status, second.rounds) == (first.status, first.rounds)
        assert all_external or not network._built  # the fast path built no graph ...
        assert_same_graph(reference, network, 2.0, force)  # ... and this access evaluated it
        one, other = state_arrays(first), state_arrays(second)
        assert one.keys() == other.keys()
        for name in one:
            if one[name].dtype.kind == "f":
                close(one[name], other[name], force, name)
            else:
                np.testing.assert_array_equal(one[name], other[name], err_msg=name)
        rule = resolve(mode, options)["internal_weights"]
        used = dynnet.solve.scheduler.internal_weights(network, rule)
        np.testing.assert_array_equal(other["internal_weights"], used)
        np.testing.assert_array_equal(network.internal_weights(), used)
        if math.isfinite(second.max_penetration) and second.status != "diverged":
            assert_signals_are_the_final_states(network)


def assert_signals_are_the_final_states(network: DynamicNetwork) -> None:
    """The graph's ``chi4`` and signals are the output functions of the committed state,
    checked without the engines: every node's ``chi4`` holds its neighbours' committed ``chi1``,
    every internal edge's signal is :func:`dynnet.formulas.internal_signal` at the final
    positions, and the force edges' signals into each node sum to the contact distribution
    (:func:`dynnet.contact.force.forces_on_nodes`) of the final contacts."""
    graph, positions = network.graph, network.positions()
    d = positions - network.rest_positions
    for node in network.nodes:
        neighbours = set(graph.predecessors(node.id)) | set(graph.successors(node.id))
        assert set(node.chi4) == neighbours
        for u in neighbours:
            np.testing.assert_array_equal(node.chi4[u].chi1, positions[u])
    contact_sum = np.zeros((network.n_nodes, 3))
    force_edges = False
    for u, v, data in graph.edges(data=True):
        edge = data["edge"]
        if isinstance(edge, InternalEdge):
            expected = formulas.internal_signal(edge.K, edge.weight, d[u], d[v])
            np.testing.assert_allclose(edge.signal, expected, rtol=1e-12, atol=1e-12)
        elif isinstance(edge, ForceEdge):
            contact_sum[v] += edge.signal
            force_edges = True
        else:
            assert isinstance(edge, ExternalEdge)
    if force_edges:
        corr = network.correspondences()
        forces = np.array([network.node(int(v)).contact.force for v in corr.vertices])
        expected = forces_on_nodes(network.n_nodes, corr, forces)
        scale = max(1.0, float(np.abs(forces).max(initial=0.0)))
        np.testing.assert_allclose(contact_sum, expected, rtol=1e-9, atol=1e-9 * scale)


def test_the_direct_solvers_graph_holds_its_final_state():
    """No rounds: the graph holds the final state (``chi3`` = outer iterations,
    ``chi1_previous = P``), the internal edges' factors used, and ``chi4`` and the signals
    computed from the final positions and contact forces."""
    bodies = boxes(7, 2, rigid=False)
    for options in (None, {"internal_weights": "newton"}):
        network = DynamicNetwork.from_meshes(bodies)
        result = dynnet.run(network, engine="direct", options=options)
        assert result.engine == "direct" and result.rounds >= 1
        assert not network._built
        for node in network.nodes:
            assert node.chi3 == result.rounds
            np.testing.assert_array_equal(node.chi1_previous, node.P)
        rule = resolve("converging", options)["internal_weights"]
        used = dynnet.solve.scheduler.internal_weights(network, rule)
        np.testing.assert_array_equal(network.internal_weights(), used)
        np.testing.assert_array_equal(state_arrays(result)["internal_weights"], used)
        assert_signals_are_the_final_states(network)
        assert any(isinstance(d["edge"], ForceEdge) for _, _, d in network.graph.edges(data=True))


def test_a_new_run_discards_what_an_earlier_run_left_to_evaluate():
    """The evaluation handed to the network at the end of a run is dropped by the next run's
    engine (it would describe a state that is gone), and the next run's graph is its own."""
    bodies = boxes(11, 1, rigid=True)
    network = DynamicNetwork.from_meshes(bodies)
    # the reference's detector (on the grid: a contact's normal is compared to 1e-9)
    snapped = Snapped(default_detector(resolve("converging", {}), network.mean_edge_length()))
    dynnet.run(network, snapped, engine="vectorized", alpha=0.05, max_rounds=5)
    assert network._pending is not None
    dynnet.run(network, snapped, engine="vectorized", alpha=0.05, max_rounds=2)
    reference, _ = run(bodies, "object", "converging", {}, 0.05, 2)
    assert_same_graph(reference, network, 2.0, 10.0)
    assert network._pending is None  # evaluated by that access, once


def test_the_multilevel_rounds_leave_the_graph_of_their_final_state():
    """``options={"levels": 2}`` (a fine network with a coarse one): the graph after the run
    holds the final committed state as the other engines leave it: every node's ``chi1`` the
    engine's committed positions and ``chi3`` its rounds, ``chi4`` and every signal the output
    functions of that state."""
    from dynnet.testing.scenes import sphere_into_box

    network = DynamicNetwork.from_meshes(sphere_into_box(segments=32, rings=17, divisions=10))
    scheduler = dynnet.Scheduler(network, engine="vectorized", options={"levels": 2},
                                 max_rounds=40)  # fmt: skip
    result = scheduler.run()
    assert scheduler.engine.coarse and len(scheduler.engine.sizes) == 2  # a coarse network
    assert result.rounds >= 1 and not network._built
    for node in network.nodes:
        assert node.chi3 == result.rounds
    np.testing.assert_array_equal(network.positions(), scheduler.engine.chi1)
    assert_signals_are_the_final_states(network)
    assert any(isinstance(d["edge"], ForceEdge) for _, _, d in network.graph.edges(data=True))
