"""One round of the paper's network on a 5-node chain, every number worked out by hand.

Object A (k = 1): node 0 fixed at x = 0, nodes 1, 2 mobile at x = 1, 2; edges 0-1, 1-2.
Object B (k = 2): node 3 mobile at x = 1.6, node 4 fixed at x = 2.6; edge 3-4.
The tips 2 and 3 overlap by 0.4. All motion is along x.
"""

import numpy as np
import pytest

from dynnet import DynamicNetwork, Material, Scheduler, run

X = np.array([0.0, 1.0, 2.0, 1.6, 2.6])


def chain(**kwargs) -> DynamicNetwork:
    P = np.zeros((5, 3))
    P[:, 0] = X
    return DynamicNetwork.from_arrays(
        P,
        [0, 0, 0, 1, 1],
        [0, 1, 1, 1, 0],
        [[0, 1], [1, 2], [3, 4]],
        [Material(1.0), Material(2.0)],
        **kwargs,
    )


def tips_overlap(x):
    """Cv: the tips correspond while A's tip is right of B's."""
    return {2: [3], 3: [2]} if x[2, 0] > x[3, 0] else {}


def always_in_contact(x):
    return {2: [3], 3: [2]}


def test_initial_state_moves_tips_by_stiffness_share():
    """2.10 with k_A = 1, k_B = 2: node 2 moves 2/3 of 0.4, node 3 moves 1/3: both at 26/15."""
    net = chain()
    scheduler = Scheduler(net, tips_overlap, mode="paper", alpha=0.5)
    scheduler.initialise()
    np.testing.assert_allclose(net.positions()[:, 0], [0, 1, 26 / 15, 26 / 15, 2.6])
    assert net.node(2).chi2 == {3} and net.node(3).chi2 == {2}
    assert net.node(1).chi2 == frozenset() and all(net.node(i).chi3 == 0 for i in range(5))


def test_signals_of_round_zero_by_hand():
    """d = (0, 0, -4/15, 2/15, 0). Internal: 1->2 gives 0.5(0 + 4/15) = 2/15 on node 2; 4->3 gives
    2(0 - 2/15) = -4/15 on node 3. External: 3->2 carries node 3's internal force -4/15; 2->3
    carries node 2's, 2/15. Totals: (0, -2/15, -2/15, -2/15, 4/15)."""
    net = chain()
    scheduler = Scheduler(net, tips_overlap, mode="paper", alpha=0.5)
    scheduler.initialise()
    scheduler.engine.snapshot()
    total, empty = scheduler.engine.forces()
    edge = lambda u, v: net.graph.edges[u, v]["edge"]  # noqa: E731
    assert edge(1, 2).signal[0] == pytest.approx(2 / 15)
    assert edge(2, 1).signal[0] == pytest.approx(-2 / 15)
    assert edge(4, 3).signal[0] == pytest.approx(-4 / 15)
    assert edge(3, 4).signal[0] == pytest.approx(4 / 15)
    assert edge(3, 2).kind == "external" and edge(3, 2).signal[0] == pytest.approx(-4 / 15)
    assert edge(2, 3).signal[0] == pytest.approx(2 / 15)
    np.testing.assert_allclose(total[:, 0], [0, -2 / 15, -2 / 15, -2 / 15, 4 / 15], atol=1e-15)
    np.testing.assert_allclose(total[:, 1:], 0)
    assert empty == 0
    # chi4 holds the neighbours' chi1 and chi2 at the start of the round
    assert set(net.node(2).chi4) == {1, 3}
    assert net.node(2).chi4[3].chi2 == {2}


def test_one_round_by_hand_contact_released():
    """alpha = 1/2, K_inv_A = I, K_inv_B = I/2: chi1(t') = (0, 14/15, 25/15, 25.5/15, 2.6); the
    tips separate, Cv is empty, no correction; chi3 = 1."""
    net = chain()
    scheduler = Scheduler(net, tips_overlap, mode="paper", alpha=0.5)
    scheduler.initialise()
    assert scheduler.step()
    np.testing.assert_allclose(net.positions()[:, 0], [0, 14 / 15, 25 / 15, 25.5 / 15, 2.6])
    assert all(net.node(i).chi2 == frozenset() for i in range(5))
    assert [net.node(i).chi3 for i in range(5)] == [1] * 5
    record = scheduler.history[0]
    assert record.max_penetration == 0.0 and record.contacts == 2 and record.penetrating == 0
    assert record.max_force == pytest.approx(2 / 15)
    assert record.max_force_all == pytest.approx(4 / 15)
    assert record.alpha == 0.5
    assert not net.graph.has_edge(3, 2), "external edges follow chi2: gone once omega = 0"


def test_one_round_by_hand_with_correction():
    """Contact held: the correction moves node 2 by 2/3 and node 3 by 1/3 of their gap in
    chi1(t'), both to 76/45 (2.9)."""
    net = chain()
    scheduler = Scheduler(net, always_in_contact, mode="paper", alpha=0.5)
    scheduler.initialise()
    scheduler.step()
    np.testing.assert_allclose(net.positions()[:, 0], [0, 14 / 15, 76 / 45, 76 / 45, 2.6])


def test_half_correction_rule():
    """correction="half": both tips move half of 0.4 at the start, to 1.8 (2.10)."""
    net = chain()
    scheduler = Scheduler(
        net, tips_overlap, mode="paper", alpha=0.5, options={"correction": "half"}
    )
    scheduler.initialise()
    np.testing.assert_allclose(net.positions()[[2, 3], 0], [1.8, 1.8])


def test_empty_chi2_of_the_source_is_counted_not_divided_by():
    """Cv = {2: [3]} only: edge 3 -> 2 has omega = 1 but #chi2(3) = 0; node 3's internal force is
    passed on whole and the round records one empty_chi2_division."""
    net = chain()
    scheduler = Scheduler(net, lambda x: {2: [3]}, mode="paper", alpha=0.5)
    scheduler.initialise()
    scheduler.engine.snapshot()
    total, empty = scheduler.engine.forces()
    assert empty == 1
    d3 = net.node(3).chi1[0] - 1.6
    internal_on_3 = 2.0 * (0.0 - d3)
    assert net.graph.edges[3, 2]["edge"].signal[0] == pytest.approx(internal_on_3)
    scheduler.step()
    assert scheduler.history[-1].empty_chi2_divisions == 1


def test_fixed_nodes_carry_reaction_so_the_literal_force_test_never_passes():
    """Force test over all nodes (the paper) vs mobile only, on a chain that balances its mobile
    nodes: 'all' never passes (the supports' reaction stays: the run ends "stalled" once the
    residual has not fallen for stall_rounds), 'mobile' converges (paper-findings item 8)."""
    literal = run(
        chain(), tips_overlap, mode="paper", alpha=0.3, max_rounds=300, eps1=1e-3, eps2=1e-6
    )
    assert literal.status == "stalled" and literal.history[-1].max_force_all > 0.1
    assert literal.rounds < 300
    mobile = run(
        chain(),
        always_in_contact,
        mode="paper",
        alpha=0.3,
        max_rounds=2000,
        eps1=1e-3,
        eps2=1e-9,
        options={"balance_over": "mobile"},
    )
    assert mobile.converged
    assert mobile.rounds == len(mobile.history) - 1
    # at balance the held contact keeps the tips together
    x = mobile.network.positions()[:, 0]
    assert x[2] == pytest.approx(x[3], abs=1e-9)
