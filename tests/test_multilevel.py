"""The multilevel rounds (options levels > 1): the coarse networks, their correction as defined
in dynnet/solve/engines/multilevel.py, and that the rounds still converge to a certified state."""

import numpy as np
import pytest
import scipy.sparse as sp

import dynnet
from dynnet import formulas
from dynnet.contact.creases import ContactRows
from dynnet.errors import InputError
from dynnet.scenarios import load_scenario
from dynnet.solve.engines.multilevel import MultilevelEngine
from dynnet.solve.multilevel import Hierarchy, aggregate, strong
from dynnet.testing import sphere_into_box


def _laplacian(n: int, edges: np.ndarray, weights: np.ndarray, mobile: np.ndarray) -> np.ndarray:
    """The weighted graph Laplacian, edge by edge, mobile rows and columns (dense)."""
    L = np.zeros((n, n))
    for (i, j), w in zip(edges, weights, strict=True):
        L[i, i] += w
        L[j, j] += w
        L[i, j] -= w
        L[j, i] -= w
    return L[np.ix_(mobile, mobile)]


def test_aggregates_cover_every_node_and_are_connected():
    """Every node is in exactly one aggregate, and every aggregate is connected in the graph."""
    rng = np.random.default_rng(3)
    n = 60
    i, j = rng.integers(0, n, 200), rng.integers(0, n, 200)
    keep = i != j
    A = sp.coo_matrix((-np.ones(keep.sum()), (i[keep], j[keep])), shape=(n, n))
    A = sp.csr_matrix(A + A.T)
    owner = aggregate(A)
    assert owner.shape == (n,) and owner.min() == 0
    assert set(owner.tolist()) == set(range(owner.max() + 1))
    for a in range(owner.max() + 1):
        members = np.flatnonzero(owner == a)
        sub = A[members][:, members]
        parts = sp.csgraph.connected_components(sub, directed=False)[0]
        assert parts == 1, (a, members)


def test_strong_connections_drop_the_edges_of_a_hub():
    """An edge to a node joined to many is weak relative to the diagonals (a hub's star)."""
    star = np.zeros((6, 6))
    star[0, 1:] = star[1:, 0] = -1.0
    star[1, 2] = star[2, 1] = -1.0
    A = sp.csr_matrix(star - np.diag(star.sum(axis=1)))
    kept = strong(A, 0.5).toarray() != 0
    assert kept[1, 2] and kept[2, 1]  # between two nodes of degree 2
    assert not kept[0, 3]  # a hub of degree 5 and a leaf: 1 < 0.5 sqrt(5 * 1)


def test_a_two_level_vcycle_is_its_formula():
    """``B r``: one weighted Jacobi round, the exact coarse correction, one more Jacobi round."""
    net = dynnet.DynamicNetwork.from_meshes(sphere_into_box())
    mobile = np.flatnonzero(net.status == 1)
    L = _laplacian(net.n_nodes, net.internal_edges, net.internal_weights(), mobile)
    hierarchy = Hierarchy.build(sp.csr_matrix(L), 2, coarsest=10)
    assert len(hierarchy.levels) == 2
    fine = hierarchy.levels[0]
    P = fine.P.toarray()
    W = np.diag(fine.jacobi)
    np.testing.assert_allclose(fine.jacobi * np.diag(L), fine.jacobi[0] * L[0, 0])  # omega / D
    r = np.random.default_rng(0).standard_normal((len(mobile), 3))
    x = W @ r
    x = x + P @ np.linalg.solve(P.T @ L @ P, P.T @ (r - L @ x))
    x = x + W @ (r - L @ x)
    np.testing.assert_allclose(hierarchy.vcycle(r), x, rtol=1e-10, atol=1e-12)


def test_the_vcycle_is_a_convergent_preconditioner():
    """``B L`` has its spectrum in (0, 1]: the cycle as an iteration reduces every error."""
    net = dynnet.DynamicNetwork.from_meshes(sphere_into_box())
    mobile = np.flatnonzero(net.status == 1)
    L = _laplacian(net.n_nodes, net.internal_edges, net.internal_weights(), mobile)
    hierarchy = Hierarchy.build(sp.csr_matrix(L), 4, coarsest=10)
    B = hierarchy.vcycle(np.eye(len(mobile)))
    np.testing.assert_allclose(B, B.T, atol=1e-10)
    values = np.linalg.eigvals(B @ L).real
    assert values.min() > 0.05 and values.max() < 1.0 + 1e-9


def _pressed_engine():
    """The sphere pressed into the box after 12 multilevel rounds, with three networks (78,
    about 14 and 1 mobile nodes)."""
    net = dynnet.DynamicNetwork.from_meshes(sphere_into_box())
    scheduler = dynnet.Scheduler(net, engine="vectorized")
    scheduler.engine = MultilevelEngine(net, scheduler.model, scheduler._weights, 3, coarsest=10)
    scheduler.initialise()
    for _ in range(12):
        scheduler.step()
    engine = scheduler.engine
    assert np.count_nonzero(engine.contact_forces > 0) > 3  # the test needs pressed contacts
    return net, scheduler, engine


def test_the_residual_is_the_sum_of_the_networks_signals():
    """The coarse levels start from the fine network's own signals: ``s_in - A d + G^T lambda``
    on the mobile nodes is what the vectorised engine's output functions sum."""
    net, _, engine = _pressed_engine()
    force, _ = engine.forces()
    np.testing.assert_allclose(engine.residual(engine.chi1).reshape(-1, 3),
                               force[engine.mobile], rtol=1e-10, atol=1e-10)  # fmt: skip


def _pressed_rows(engine):
    """Every pressed row of the committed state (the detector's and the crease rows), by hand:
    its nodes, coefficients, normal and force."""
    corr = engine.correspondences
    rows = [([int(corr.vertices[c]), *corr.targets[3 * c : 3 * c + 3].tolist()],
             [1.0, *(-corr.weights[3 * c : 3 * c + 3]).tolist()], corr.normals[c],
             float(engine.contact_forces[c])) for c in range(len(corr))]  # fmt: skip
    creases, forces = engine.model.crease_state(corr)
    rows += [(creases.nodes[c].tolist(), creases.coefficients[c].tolist(), creases.normals[c],
              float(forces[c])) for c in range(len(creases))]  # fmt: skip
    every = ContactRows.of(corr).join(creases)
    D = dynnet.contact.force.compliance(engine.network, every)
    return [(*row, D[c]) for c, row in enumerate(rows) if row[3] > 0]


def _gap_row(engine, nodes, coefficients, normal):
    """The change of a row's gap per displacement of the mobile nodes, ``(3m,)``."""
    slot = {int(v): s for s, v in enumerate(engine.mobile)}
    g = np.zeros(3 * len(engine.mobile))
    for node, c in zip(nodes, coefficients, strict=True):
        if node in slot:
            g[3 * slot[node] : 3 * slot[node] + 3] += c * np.asarray(normal)
    return g


def test_the_coarse_network_holds_the_pressed_contacts_as_springs():
    """The first coarse network is ``P^T (A + G^T W G) P``, ``W = 1 / (alpha D)`` over the
    pressed rows (the detector's and the crease rows), built here row by row."""
    net, scheduler, engine = _pressed_engine()
    alpha = scheduler.step_rule(scheduler.rounds, scheduler.history)
    engine._pressed = None  # rebuild them now, from this state (not reused from a past round)
    engine.coarse_correction(engine.chi1, alpha)
    mobile = engine.mobile
    L = _laplacian(net.n_nodes, net.internal_edges, net.internal_weights(), mobile)
    obj = net.object_index[mobile]
    A = sum(np.kron(L * np.outer(obj == o, obj == o), material.K)
            for o, material in enumerate(net.materials))  # fmt: skip
    for nodes, coefficients, normal, _, D in _pressed_rows(engine):
        g = _gap_row(engine, nodes, coefficients, normal)
        A += np.outer(g, g) / (alpha * D)
    P = engine._prolongations[0].toarray()
    np.testing.assert_allclose(engine._coarse.levels[0].A.toarray(), P.T @ A @ P,
                               rtol=1e-9, atol=1e-9 * np.abs(A).max())  # fmt: skip


def test_a_multilevel_round_is_the_transition_plus_the_coarse_correction():
    """``chi1(t')`` of a multilevel round: the vectorised engine's transition, then
    ``P B_c P^T r`` at it on the mobile nodes (fixed nodes never move), where ``r`` counts every
    pressed row's force as its update leaves it after the gap the transition opened,
    ``formulas.contact_force_update(lambda, g . (chi1(t') - chi1), alpha, D)``."""
    net, scheduler, engine = _pressed_engine()
    force, _ = engine.forces()
    alpha = scheduler.step_rule(scheduler.rounds, scheduler.history)
    plain = dynnet.solve.engines.vectorized.VectorizedEngine.transition(engine, force, alpha, 0.7)
    staged = engine.transition(force, alpha, 0.7)
    first = engine._prolongations[0]
    moved = (plain - engine.chi1)[engine.mobile].ravel()
    r = engine.residual(plain)
    for nodes, coefficients, normal, lam, D in _pressed_rows(engine):
        g = _gap_row(engine, nodes, coefficients, normal)
        after = formulas.contact_force_update(lam, g @ moved, alpha, D)
        r = r + g * (after - lam)
    expected = np.array(plain)
    expected[engine.mobile] += (first @ engine._coarse.vcycle(first.T @ r)).reshape(-1, 3)
    np.testing.assert_allclose(staged, expected, rtol=1e-12, atol=1e-12)
    fixed = net.status == 0
    np.testing.assert_array_equal(staged[fixed], engine.chi1[fixed])
    assert np.abs(staged - plain).max() > 1e-6  # the coarse levels did move the nodes


def test_anderson_mixes_the_rounds_only_while_the_contact_rows_stay():
    """With ``anderson = 3`` the engine keeps the results of up to four rounds; the history
    starts again (one entry: the round's own result is committed) in every round whose contact
    rows differ from the last round's, and no mixed contact force is negative."""
    net, scheduler, engine = _pressed_engine()
    engine.anderson = 3
    engine._history = []
    lengths, same = [], []
    for _ in range(25):
        before = engine._history[-1][3] if engine._history else None
        if not scheduler.step():
            break
        key = engine._history[-1][3]
        lengths.append(len(engine._history))
        same.append(before is not None and np.array_equal(before, key))
        assert (engine.contact_forces >= 0).all()
    lengths = np.array(lengths)
    assert (lengths[~np.array(same)] == 1).all()
    assert lengths.max() == 4  # the contact rows did stay for a while: the rounds were mixed
    assert (lengths <= 4).all()


@pytest.mark.parametrize(
    "name", ["paper", "sphere-into-edge", "box-corner-into-sphere", "paper-rigid-sphere"]
)
def test_multilevel_rounds_converge_and_are_certified(name):
    """On the paper's scene, a sphere on an edge, a box pressed on its corner (with crease rows)
    and a rigid sphere the multilevel rounds (with Anderson mixing, their default) reach a state
    the certificate passes, in at most a quarter more rounds than the single level."""
    net = load_scenario(name).network()
    single = dynnet.run(net, engine="vectorized", max_rounds=1500)
    multi = dynnet.run(net, engine="vectorized", max_rounds=1500, options={"levels": 4})
    assert multi.status == "converged", multi.certificate.summary()
    assert multi.certificate.passed
    assert multi.settings["options"]["levels"] == 4
    # with a coarse network (sphere-into-edge's fine network is too small for one) the multilevel
    # defaults apply: momentum 0.3 and Anderson mixing of 3 rounds
    coarse = multi.settings["momentum"] == 0.3
    assert multi.settings["options"]["anderson"] == (3 if coarse else "off")
    assert coarse or name == "sphere-into-edge"
    assert multi.rounds <= 1.25 * single.rounds, (multi.rounds, single.rounds)


def test_levels_are_refused_on_the_object_engine_and_without_contact_forces():
    net = dynnet.DynamicNetwork.from_meshes(sphere_into_box())
    with pytest.raises(InputError, match="vectorised engine only"):
        dynnet.Scheduler(net, engine="object", options={"levels": 3})
    with pytest.raises(InputError, match="levels > 1 needs options.contact = 'force'"):
        dynnet.run(net, mode="paper", engine="vectorized", options={"levels": 2})
    loose = load_scenario("three-objects").network()  # its ball is held by contacts alone
    with pytest.raises(InputError, match="object 'ball' has .* no internal edge path"):
        dynnet.run(loose, engine="vectorized", options={"levels": 2})
    for bad in (0, 2.5, True):
        with pytest.raises(InputError, match="options.levels"):
            dynnet.run(net, engine="vectorized", options={"levels": bad})


def test_auto_runs_the_multilevel_rounds_when_levels_are_asked_for():
    """``engine="auto"`` would pick the direct solver for the paper's scene; with ``levels`` it
    runs the rounds those levels belong to, and says why."""
    from dynnet.solve.direct import choose_engine

    net = load_scenario("paper").network()
    assert choose_engine(net).engine == "direct"
    choice = choose_engine(net, options={"levels": 3})
    assert choice.engine == "vectorized" and "levels 3" in choice.reason
