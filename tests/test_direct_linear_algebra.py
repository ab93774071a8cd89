"""The direct solver's linear algebra against plain dense numpy: the block of ``L^-1`` kept over
the contact nodes, the Schur complement ``G A^-1 G^T``, the active-set solves on an old factor;
and the active set's first guess."""

import numpy as np
import pytest

from dynnet import DynamicNetwork, Material
from dynnet.meshes import Body, subdivided_box, uv_sphere
from dynnet.scenarios import load_scenario
from dynnet.solve.direct import (
    BORDERED_FROM,
    QUICK_STEPS,
    _ActiveBlock,
    _Contacts,
    _detect,
    _Model,
    _start,
    solve_equilibrium,
)
from dynnet.solve.measures import as_detector
from dynnet.solve.modes import resolve
from dynnet.solve.scheduler import internal_weights

#: relative agreement of the fast and the plain computations
TOLERANCE = 1e-10


def pressed_scene(h_ball: float):
    """A sphere pushed into a box (the ball's K with ``h_ball``), and its contacts at rest."""
    net = DynamicNetwork.from_meshes([
        Body("box", subdivided_box(1.0, 4), Material(1.0), fixed="z <= -0.4"),
        Body("ball", uv_sphere(0.4, 10, 10), Material(3.0, h_ball), fixed="z >= 0.82",
             translation=(0.02, 0.01, 0.82)),
    ])  # fmt: skip
    opts = resolve("converging", None)
    model = _Model(net, internal_weights(net, opts["internal_weights"]))
    detector = as_detector(None, opts, net.mean_edge_length())
    found = _detect(detector, net, net.rest_positions, None)
    return net, model, _Contacts(model, found)


def test_the_inverse_block_grows_to_the_dense_inverse():
    _, model, _ = pressed_scene(0.0)
    entry = model.objects[0]
    dense = np.linalg.inv(entry["L"].toarray())
    ids = entry["ids"]
    rng = np.random.default_rng(1)
    first = rng.choice(ids, 30, replace=False)
    second = np.union1d(first[:10], rng.choice(ids, 40, replace=False))  # old and new nodes
    for nodes in (first, second):
        local = model.local[nodes]
        block = model.inverse_block(0, nodes)
        np.testing.assert_allclose(block, dense[np.ix_(local, local)], rtol=TOLERANCE,
                                   atol=TOLERANCE * np.abs(dense).max())  # fmt: skip
    # only the new nodes were solved for: the block holds each node once
    assert len(entry["inverse"].known) == len(np.union1d(first, second))


@pytest.mark.parametrize("h_ball", [0.0, 0.25])  # one group of K^-1 shapes, or two
def test_the_schur_complement_is_g_a_inverse_g_transposed(h_ball):
    _, model, contacts = pressed_scene(h_ball)
    assert len(contacts) > 20
    G = contacts.G().toarray()
    dense = G @ np.linalg.solve(model.A().toarray(), G.T)
    S = contacts.schur()
    np.testing.assert_allclose(S, dense, rtol=TOLERANCE, atol=TOLERANCE * np.abs(dense).max())
    np.testing.assert_allclose(S, S.T, atol=TOLERANCE * np.abs(dense).max())


def random_positive(n, rng):
    X = rng.standard_normal((n, n))
    return X @ X.T / n + 0.1 * np.eye(n)


@pytest.mark.parametrize(
    "added, dropped", [(0, 0), (5, 0), (0, 6), (4, 7), (1, 1)], ids=lambda k: str(k)
)
def test_active_block_solves_exactly_on_an_old_factor(added, dropped):
    rng = np.random.default_rng(added * 10 + dropped)
    M = random_positive(500, rng)
    block = _ActiveBlock(M)
    first = np.sort(rng.choice(500, BORDERED_FROM + 40, replace=False))
    b = rng.standard_normal(len(first))
    np.testing.assert_allclose(block.solve(first, b), np.linalg.solve(M[np.ix_(first, first)], b))
    outside = np.setdiff1d(np.arange(500), first)
    keep = np.sort(rng.choice(first, len(first) - dropped, replace=False))
    second = np.union1d(keep, rng.choice(outside, added, replace=False))
    b = rng.standard_normal(len(second))
    expected = np.linalg.solve(M[np.ix_(second, second)], b)
    np.testing.assert_allclose(block.solve(second, b), expected, rtol=1e-9, atol=1e-12)
    assert block.base is first  # solved on the old factor, not refactored


def test_active_block_refactors_small_sets():
    """Below BORDERED_FROM rows a new factorization is as fast: a small change refactors."""
    rng = np.random.default_rng(3)
    M = random_positive(120, rng)
    block = _ActiveBlock(M)
    block.solve(np.arange(100), np.ones(100))
    changed = np.arange(1, 101)  # one dropped, one added
    b = rng.standard_normal(len(changed))
    np.testing.assert_allclose(block.solve(changed, b),
                               np.linalg.solve(M[np.ix_(changed, changed)], b))  # fmt: skip
    assert block.base is changed


def test_active_block_refactors_after_large_changes():
    rng = np.random.default_rng(7)
    M = random_positive(BORDERED_FROM + 70, rng)
    base = BORDERED_FROM + 50
    block = _ActiveBlock(M)
    block.solve(np.arange(base), np.ones(base))
    changed = np.arange(base // 8, base + 20)  # base / 8 dropped, 20 added: more than base / 8
    b = rng.standard_normal(len(changed))
    np.testing.assert_allclose(block.solve(changed, b),
                               np.linalg.solve(M[np.ix_(changed, changed)], b))  # fmt: skip
    assert block.base is changed


def test_the_first_active_set_takes_one_object_of_the_new_contacts():
    carried = np.array([0.0, 2.0, 0.0, 0.0, 0.0, 1.0, 0.0])
    penetrating = np.array([True, True, True, True, True, False, False])
    owner = np.array([0, 0, 1, 1, 1, 1, 0])
    # pressed before: 1 and 5; new and penetrating: 0 (object 0), 2, 3, 4 (object 1)
    np.testing.assert_array_equal(_start(carried, penetrating, owner), [0, 1, 5])
    # nothing pressed before: of 0, 1 (object 1 here) and 2, 3, 4 (object 0), the fewer
    np.testing.assert_array_equal(_start(np.zeros(7), penetrating, 1 - owner), [0, 1])
    np.testing.assert_array_equal(_start(carried, np.zeros(7, bool), owner), [1, 5])


def test_the_active_set_starts_again_when_the_one_object_start_wanders():
    """The rigid sphere's contacts tested from both sides act on the same cube nodes: from one
    object's penetrating contacts the loop does not settle, from all of them it does."""
    net = load_scenario("paper-rigid-sphere").network()
    result = solve_equilibrium(net, options={"margin": 0.05})
    assert result.converged
    steps = result.settings["solver"]["inner_steps"]
    assert steps[0] > QUICK_STEPS  # the first outer iteration started again
