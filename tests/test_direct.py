"""The direct equilibrium solver (dynnet.solve.direct): KKT conditions, agreement with the rounds, a
case checked by hand, errors.

Every check of the final state is recomputed here from what the nodes show (``chi1``, ``chi2``
with weights, the contact point and force) and the internal edges on the graph, not from the
solver's own arrays.
"""

import math

import numpy as np
import pytest

import dynnet
from dynnet import DynamicNetwork, Material
from dynnet.collision.base import Correspondences
from dynnet.errors import InputError
from dynnet.meshes import Body, subdivided_box, uv_sphere
from dynnet.solve.direct import solve_equilibrium

#: the rounds and the direct solution must agree within this many mean edge lengths (the
#: converging-formulation note measured 0.9-1.7 % on the paper's scene; here ~0.1-0.3 %)
AGREEMENT = 0.02


def two_boxes():
    """A smaller stiffer box pressed 0.1 into a larger one, slightly off centre."""
    return DynamicNetwork.from_meshes([
        Body("a", subdivided_box(1.0, 4), Material(1.0), fixed="z <= -0.4"),
        Body("b", subdivided_box(0.7, 4), Material(2.0), fixed="z >= 0.75",
             translation=(0.03, 0.02, 0.8)),
    ])  # fmt: skip


def sphere_on_box():
    """A sphere (k = 3) pushed 0.08 into the top of a box (k = 1)."""
    return DynamicNetwork.from_meshes([
        Body("box", subdivided_box(1.0, 4), Material(1.0), fixed="z <= -0.4"),
        Body("ball", uv_sphere(0.4, 12, 12), Material(3.0), fixed="z >= 0.82",
             translation=(0.02, 0.01, 0.82)),
    ])  # fmt: skip


SCENES = {"two_boxes": two_boxes, "sphere_on_box": sphere_on_box}


def state_of(net):
    """Positions, net force on every node and the contacts, from the nodes and the graph."""
    x = net.positions()
    d = x - net.rest_positions
    force = np.array(net.external_input, dtype=float)
    for u, v, kind in net.graph.edges(data="kind"):
        if kind == "internal":
            edge = net.graph.edges[u, v]["edge"]
            force[v] += edge.weight * edge.K @ (d[u] - d[v])
    contacts = []
    for node in net.nodes:
        if node.contact is None:
            continue
        lam, n = node.contact.force, node.contact.normal
        force[node.id] += lam * n
        point = np.zeros(3)
        for m, beta in node.chi2_weights.items():
            force[m] -= beta * lam * n
            point += beta * x[m]
        contacts.append((node.id, lam, float(n @ (x[node.id] - point)), node.contact.gap))
    return x, force, contacts


@pytest.fixture(scope="module", params=sorted(SCENES))
def solved(request):
    net = SCENES[request.param]()
    result = solve_equilibrium(net)
    return request.param, net, result, net.positions()


def test_kkt_conditions(solved):
    _, net, result, _ = solved
    assert result.status == "converged"
    length = net.mean_edge_length()
    x, force, contacts = state_of(net)
    mobile = net.status == 1
    # balance of every mobile node
    residual = np.linalg.norm(force[mobile], axis=1).max()
    assert residual < result.eps2
    assert math.isclose(residual, result.history[-1].max_force, rel_tol=1e-6, abs_tol=1e-12)
    lam = np.array([c[1] for c in contacts])
    shown = np.array([c[2] for c in contacts])
    assert len(lam) > 5 and (lam > 0).sum() > 3  # a real contact problem
    # the gap recomputed from chi1 and chi2's weights is the one the node shows
    np.testing.assert_allclose(shown, [c[3] for c in contacts], atol=1e-12)
    # measured from the gap the contacts are held at (the converging mode's margin, 0.1 L)
    margin = result.settings["options"]["margin"] * length
    assert margin == pytest.approx(0.1 * length)
    gap = shown - margin
    assert (lam >= 0).all()
    assert gap.min() > -1e-3 * length  # no penetration beyond the compliance's share
    # complementarity: pressed contacts are at the margin, open ones carry nothing
    assert np.abs(gap[lam > 1e-3 * lam.max()]).max() < 1e-3 * length
    assert (lam[gap > 1e-3 * length] == 0).all()
    assert np.abs(lam * gap).max() < 1e-4 * lam.max() * length
    # the contact forces balance each other and the supports: nothing else pushes
    assert np.linalg.norm(force.sum(axis=0)) < 1e-9 * max(1.0, lam.sum())
    # fixed nodes did not move
    np.testing.assert_array_equal(x[~mobile], net.rest_positions[~mobile])


def test_result_and_node_state(solved):
    _, net, result, _ = solved
    assert result.engine == "direct" and result.settings["engine"] == "direct"
    assert result.settings["mode"] == "converging"
    assert result.rounds == len(result.history) >= 1
    assert [r.round for r in result.history] == list(range(1, result.rounds + 1))
    assert all(math.isnan(r.alpha) and r.empty_chi2_divisions == 0 for r in result.history)
    assert result.max_penetration < result.eps1
    assert all(node.chi3 == result.rounds for node in net.nodes)
    touching = [node for node in net.nodes if node.contact is not None]
    assert len(touching) == result.history[-1].contacts
    for node in touching:
        assert len(node.chi2) == len(node.chi2_weights) and node.chi2
        assert math.isclose(sum(node.chi2_weights.values()), 1.0)
        assert all(net.object_index[m] != node.object for m in node.chi2)


def test_schur_and_kkt_methods_agree():
    net = two_boxes()
    first = solve_equilibrium(net, method="schur")
    x_schur = net.positions()
    second = solve_equilibrium(net, method="kkt")
    np.testing.assert_allclose(net.positions(), x_schur, atol=1e-9)
    assert first.rounds == second.rounds
    assert second.settings["solver"]["method"] == "kkt"


@pytest.mark.parametrize(
    "scene, engine",
    [("two_boxes", "vectorized"), ("two_boxes", "object"), ("sphere_on_box", "vectorized")],
)
def test_rounds_reach_the_direct_solution(scene, engine):
    net = SCENES[scene]()
    solve_equilibrium(net)
    x_direct = net.positions()
    force_direct = {n.id: n.contact.force for n in net.nodes if n.contact is not None}
    rounds = dynnet.run(net, engine=engine, max_rounds=400)
    assert rounds.converged
    force_rounds = {n.id: n.contact.force for n in net.nodes if n.contact is not None}
    # the same contact set, up to contacts that carry almost nothing in either solution ...
    largest = max(force_direct.values())
    for v in {v for v, f in force_direct.items() if f > 0} ^ {
        v for v, f in force_rounds.items() if f > 0
    }:
        assert max(force_direct.get(v, 0.0), force_rounds.get(v, 0.0)) < 0.05 * largest, v
    distance = np.linalg.norm(net.positions() - x_direct, axis=1)
    length = net.mean_edge_length()
    assert distance.max() < AGREEMENT * length  # ... and the same shape
    assert distance.mean() < 0.25 * AGREEMENT * length
    moved = np.linalg.norm(x_direct - net.rest_positions, axis=1).max()
    assert moved > 5 * distance.max()  # the agreement is not trivial


# --- two springs meeting: checked by hand ----------------------------------------------------


class TipDetector:
    """Node 5 (tip of B) touches node 3 (tip of A) through A's triangle (3, 1, 2) at corner 3,
    normal +z, always (a contact band that never lets go)."""

    def __call__(self, positions, topology):
        gap = positions[5, 2] - positions[3, 2]
        return Correspondences.on_triangles(
            [5], [[3, 1, 2]], [[1.0, 0.0, 0.0]], [0], [[0.0, 0.0, 1.0]], [gap]
        )


def two_springs(k1, k2, h, overlap):
    """A: fixed 0 -- mobile tip 3 at z = 1 (fixed 1, 2 only span the triangle); B: fixed 4 at
    z = 2 -- mobile tip 5 at z = 1 - overlap."""
    P = [[0, 0, 0], [1, 0, 1], [0, 1, 1], [0, 0, 1], [0, 0, 2], [0, 0, 1 - overlap]]
    return DynamicNetwork.from_arrays(
        P, [0, 0, 0, 0, 1, 1], [0, 0, 0, 1, 0, 1], [[0, 3], [4, 5]],
        [Material(k1, h), Material(k2, h)],
    )  # fmt: skip


@pytest.mark.parametrize("k1, k2, h", [(1.0, 3.0, 0.0), (2.0, 0.5, 0.0), (1.0, 3.0, 0.25)])
def test_two_springs_split_the_overlap_by_compliance(k1, k2, h):
    overlap, eps = 0.1, 1e-3
    net = two_springs(k1, k2, h, overlap)
    touching = {"margin": 0.0}  # the tips meet (the k2 / (k1 + k2) split of the overlap)
    result = solve_equilibrium(net, TipDetector(), options=touching, compliance=eps)
    assert result.converged
    d = net.positions() - net.rest_positions
    n = np.array([0.0, 0.0, 1.0])
    K1_inv, K2_inv = (m.K_inv for m in net.materials)
    # the spring to a fixed node has factor 1; the compliance along n is 1/k either way
    c1, c2 = n @ K1_inv @ n, n @ K2_inv @ n
    lam = overlap / ((c1 + c2) * (1.0 + eps))  # g = -eps * (c1 + c2) * lambda
    assert math.isclose(net.node(5).contact.force, lam, rel_tol=1e-9)
    np.testing.assert_allclose(d[3], -lam * K1_inv @ n, atol=1e-12)
    np.testing.assert_allclose(d[5], lam * K2_inv @ n, atol=1e-12)
    # the meeting point splits the overlap in proportion to the compliances: A's tip moves
    # k2 / (k1 + k2) of it (up to the 1e-3 compliance)
    assert math.isclose(-d[3, 2] / overlap, (1 / k1) / (1 / k1 + 1 / k2) / (1 + eps), rel_tol=1e-9)
    assert math.isclose(-d[3, 2] / d[5, 2], k2 / k1, rel_tol=1e-9)
    # the rounds reach the same point (they have no compliance: off by ~eps * overlap)
    rounds = dynnet.run(net, TipDetector(), options=touching, max_rounds=2000)
    assert rounds.converged
    np.testing.assert_allclose(net.positions()[[3, 5]], net.rest_positions[[3, 5]] + d[[3, 5]],
                               atol=rounds.eps1)  # fmt: skip


def test_without_contact_the_external_input_is_balanced():
    bodies = [
        Body("a", subdivided_box(1.0, 2), Material(1.0), fixed="z <= -0.4"),
        Body("b", subdivided_box(1.0, 2), Material(2.0), fixed="z >= 3.4", translation=(0, 0, 3)),
    ]
    n = sum(b.n_nodes for b in bodies)
    gravity = np.tile([0.0, 0.0, -0.01], (n, 1))
    net = DynamicNetwork.from_meshes(bodies, external_input=gravity)
    result = solve_equilibrium(net)
    assert result.converged and result.rounds == 1 and result.history[-1].contacts == 0
    x, force, contacts = state_of(net)
    assert not contacts
    mobile = net.status == 1
    assert np.linalg.norm(force[mobile], axis=1).max() < 1e-12
    assert (x[mobile, 2] < net.rest_positions[mobile, 2]).all()  # everything sagged


# --- errors ----------------------------------------------------------------------------------


def test_a_free_floating_object_is_a_clear_error():
    net = DynamicNetwork.from_meshes([
        Body("ground", subdivided_box(1.0, 2), Material(1.0), fixed="z <= -0.4"),
        Body("floating", subdivided_box(1.0, 2), Material(1.0), translation=(0, 0, 3)),
    ])  # fmt: skip
    with pytest.raises(InputError, match="floating.*not connected to any fixed node"):
        solve_equilibrium(net)
    assert np.isfinite(net.positions()).all()


@pytest.mark.parametrize(
    "kwargs, message",
    [({"method": "lu"}, "method"), ({"compliance": 0.0}, "compliance"),
     ({"max_iterations": 0}, "max_iterations"), ({"eps1": -1.0}, "eps1"),
     ({"options": {"contact": "transmitted"}}, "contact")],
)  # fmt: skip
def test_bad_arguments(kwargs, message):
    with pytest.raises(InputError, match=message):
        solve_equilibrium(two_springs(1.0, 1.0, 0.0, 0.1), TipDetector(), **kwargs)


def test_vertex_correspondences_are_refused():
    net = two_springs(1.0, 1.0, 0.0, 0.1)
    with pytest.raises(InputError, match="surface"):
        solve_equilibrium(net, lambda x: {5: [3]})


def test_callback_sees_every_outer_iteration():
    seen = []
    result = solve_equilibrium(two_boxes(), callback=seen.append)
    assert seen == result.history


def test_a_direct_solve_that_stops_improving_ends_stalled_not_at_max_iterations():
    """sphere-into-edge at twice its overlap: the outer re-linearisation cycles between contact
    sets (measured: 47 outer iterations, then "stalled"; since the smaller relaxations after a
    stall, 34 and "uncertified": balanced, with 8 edges through faces); a solve ends once its
    residual has not fallen 1 % below its best for STALL_ITERATIONS outer iterations at its
    smallest relaxation, long before max_iterations."""
    from dynnet.scenarios import load_scenario
    from dynnet.solve import direct
    from dynnet.solve.scheduler import stall_merit

    scenario = load_scenario("sphere-into-edge@2x")
    result = scenario.run(network=scenario.network(), engine="direct", max_rounds=1500)
    assert result.rounds < 200
    assert result.status in ("stalled", "converged", "uncertified")
    assert (result.status == "uncertified") == (not result.certificate.passed
                                                and result.status != "stalled")  # fmt: skip
    if result.status == "stalled":
        merits = [stall_merit(r, result.eps1, result.eps2, "mobile") for r in result.history]
        best = 0  # the last iteration that improved the best by 1 % (the solver's rule)
        for i, merit in enumerate(merits):
            if merit < 0.99 * merits[best]:
                best = i
        assert len(merits) - 1 - best >= direct.STALL_ITERATIONS - 1
        assert not result.certificate.passed
