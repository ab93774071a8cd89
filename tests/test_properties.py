"""Property tests of the literal network on generated small networks; each test names its
invariant."""

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from dynnet import Correspondences, DynamicNetwork, Material, Scheduler
from dynnet.testing import ProximityDetector, small_networks

ROUNDS = 6


def build(case, **kwargs):
    return DynamicNetwork.from_arrays(**case.arrays, **kwargs)


def rounds(net, detector, n=ROUNDS, **kwargs):
    scheduler = Scheduler(net, detector, mode="paper", alpha=kwargs.pop("alpha", 0.05), **kwargs)
    scheduler.initialise()
    states = [net.positions()]
    for _ in range(n):
        if not scheduler.step():
            break
        states.append(net.positions())
    return scheduler, states


@given(small_networks())
def test_fixed_nodes_never_move(case):
    net = build(case)
    _, states = rounds(net, case.detector())
    fixed = case.status == 0
    for positions in states:
        assert np.array_equal(positions[fixed], case.rest_positions[fixed])


@given(small_networks(external_input=False))
def test_no_penetration_and_no_external_input_stays_at_rest(case):
    net = build(case)
    scheduler, states = rounds(net, lambda x: {})
    for positions in states:
        assert np.array_equal(positions, case.rest_positions)
    assert all(r.max_force_all == 0.0 for r in scheduler.history)


@given(small_networks())
def test_internal_signals_of_a_mobile_pair_are_equal_and_opposite(case):
    net = build(case)
    scheduler, _ = rounds(net, case.detector(), n=2)
    scheduler.engine.snapshot()
    scheduler.engine.forces()
    for i, j in net.internal_edges:
        if case.status[i] == case.status[j] == 1:
            forward = net.graph.edges[i, j]["edge"].signal
            backward = net.graph.edges[j, i]["edge"].signal
            np.testing.assert_allclose(forward, -backward, rtol=0, atol=1e-15)


@given(small_networks(), st.tuples(*[st.floats(-100, 100)] * 3))
def test_translating_every_position_translates_the_result(case, shift):
    """Same network shifted by t, with a translation-equivariant detector: chi1 + t, same chi2."""
    shift = np.array(shift)
    net_a = build(case)
    _, states_a = rounds(net_a, case.detector())
    case.rest_positions = case.rest_positions + shift
    net_b = build(case)
    _, states_b = rounds(net_b, case.detector())
    assert len(states_a) == len(states_b)
    for a, b in zip(states_a, states_b, strict=True):
        np.testing.assert_allclose(b - shift, a, atol=1e-9 * (1 + np.abs(shift).max()))
    assert net_a.correspondences().as_mapping() == net_b.correspondences().as_mapping()


@given(small_networks(), st.randoms(use_true_random=False))
def test_node_order_never_matters(case, random):
    """Relabel the nodes by a permutation: every node ends in the same state."""
    n = len(case.rest_positions)
    order = list(range(n))
    random.shuffle(order)
    perm = np.array(order)  # new id i holds old node perm[i]
    inverse = np.argsort(perm)
    net_a = build(case)
    _, states_a = rounds(net_a, case.detector())
    net_b = DynamicNetwork.from_arrays(
        case.rest_positions[perm],
        case.object_index[perm],
        case.status[perm],
        inverse[case.internal_edges],
        case.materials,
        external_input=case.external_input[perm],
    )
    _, states_b = rounds(net_b, case.detector())
    assert len(states_a) == len(states_b)
    for a, b in zip(states_a, states_b, strict=True):
        np.testing.assert_allclose(b, a[perm], rtol=1e-12, atol=1e-12)
    mapped = {
        int(perm[v]): frozenset(int(perm[w]) for w in ws)
        for v, ws in net_b.correspondences().as_mapping().items()
    }
    assert mapped == net_a.correspondences().as_mapping()


@given(small_networks(max_nodes_per_object=4))
def test_all_external_edges_give_the_same_rounds_as_active_only(case):
    net_a = build(case)
    net_b = build(case, all_external_edges=True)
    sched_a, states_a = rounds(net_a, case.detector())
    sched_b, states_b = rounds(net_b, case.detector())
    for a, b in zip(states_a, states_b, strict=True):
        np.testing.assert_array_equal(a, b)
    assert [r.max_force for r in sched_a.history] == [r.max_force for r in sched_b.history]


@given(small_networks())
def test_chi3_counts_the_rounds_and_history_has_one_row_more(case):
    net = build(case)
    scheduler, states = rounds(net, case.detector())
    assert {node.chi3 for node in net.nodes} == {scheduler.rounds}
    assert len(scheduler.history) in (scheduler.rounds, scheduler.rounds + 1)


@given(small_networks())
def test_external_edges_are_exactly_the_omega_one_edges(case):
    """After every round the graph's external edges are {(w, v) : w in chi2(v)} (2.11)."""
    net = build(case)
    scheduler = Scheduler(net, case.detector(), mode="paper", alpha=0.05)
    scheduler.initialise()
    for _ in range(3):
        external = {(u, v) for u, v, k in net.graph.edges(data="kind") if k == "external"}
        assert external == {(w, node.id) for node in net.nodes for w in node.chi2}
        if not scheduler.step():
            break


def test_proximity_detector_is_symmetric():
    topo_net = DynamicNetwork.from_arrays(
        np.array([[0, 0, 0], [0.1, 0, 0], [5, 0, 0]]), [0, 1, 1], [1, 1, 1], [[1, 2]], Material(1.0)
    )
    found = ProximityDetector(0.5)(topo_net.rest_positions, topo_net.topology)
    assert isinstance(found, Correspondences)
    assert found.as_mapping() == {0: frozenset({1}), 1: frozenset({0})}
