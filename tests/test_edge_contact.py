"""Edge-edge contact rows (dynnet.contact.edges): edges kept from passing through edges."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

import dynnet
from dynnet import DynamicNetwork, Material, Scheduler
from dynnet.contact.creases import ContactRows
from dynnet.contact.edges import HOLD, EdgeContact
from dynnet.meshes import Body, subdivided_box
from dynnet.scenarios import load_scenario
from dynnet.testing import certificate_of
from dynnet.testing.checks.state import state_from_run

HALF_DIAGONAL = np.sqrt(0.5)


def crossing_ridges(depth: float = 0.08) -> list[Body]:
    """Two unit boxes (2 x 2 faces a side) turned 45 degrees to stand on an edge: the lower one's
    top ridge along y, the upper one's bottom ridge along x, ``depth`` below the lower's. The
    ridges cross between their vertices (each 0.25 from the other's middle vertex), so every
    vertex lies outside the other box and only the two ridge edges cross (4 edge-triangle
    crossings at rest)."""
    lower = subdivided_box(1.0, 2)
    lower.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 4, [0, 1, 0]))
    upper = subdivided_box(1.0, 2)
    upper.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 4, [1, 0, 0]))
    top = 2 * HALF_DIAGONAL - depth
    return [
        Body("lower", lower, Material(1.0), fixed="z <= -0.3", translation=(0.25, 0, 0)),
        Body("upper", upper, Material(1.0), fixed=f"z >= {top - 0.3}", translation=(0, 0.25, top)),
    ]


def _no_edge_rows(scheduler: Scheduler) -> None:
    """The scheduler's force contact without edge-edge rows (the rule before them)."""

    class _Nothing:
        def rows(self, *arguments):
            return ContactRows.empty(), ContactRows.empty(), np.zeros(0, np.int64)

        def crossing(self, *arguments):
            return False

    scheduler.model.edge_contact = lambda network: _Nothing()


def test_two_crossing_ridges_get_one_row_through_both():
    """The rule's row for the crossing ridges: its nodes are the two ridge edges, its weights the
    closest points of their lines (a quarter from the lower ridge's middle vertex, a quarter from
    the upper's), its normal the edges' cross product pointing from the upper body to the lower
    (-z: the first edge is the lower's), its gap minus the depth."""
    net = DynamicNetwork.from_meshes(crossing_ridges(0.08))
    contact = EdgeContact(net.topology.faces, net.topology.face_object)
    rows, kept, _ = contact.rows(net.rest_positions, reach=0.2)
    assert len(rows) == 1 and len(kept) == 0
    x = net.rest_positions[rows.nodes[0]]
    assert np.allclose(x[:2, 2], HALF_DIAGONAL) and np.allclose(x[:2, 0], 0.25)  # lower ridge
    assert np.allclose(x[2:, 2], HALF_DIAGONAL - 0.08) and np.allclose(x[2:, 1], 0.25)
    np.testing.assert_allclose(np.abs(rows.coefficients[0]), [0.5, 0.5, 0.5, 0.5], atol=1e-12)
    np.testing.assert_allclose(rows.coefficients[0].sum(), 0.0, atol=1e-12)  # equal, opposite
    np.testing.assert_allclose(rows.normals[0], [0, 0, -1], atol=1e-12)
    np.testing.assert_allclose(rows.gaps[0], -0.08, atol=1e-12)
    # the gap is the rows' linear form sum_j c_j n . x_j, as every engine measures it
    np.testing.assert_allclose(rows.coefficients[0] @ x @ rows.normals[0], rows.gaps[0])
    assert rows.keys(len(net.topology.faces))[0] < 0  # never a vertex-face row's key
    # lines farther apart than the reach: no contact, whichever way their normal points
    assert len(contact.rows(net.rest_positions, reach=0.05)[0]) == 0


def test_flat_edges_get_no_row():
    """A small box pressed flat into the middle of a larger one's top face: the lower box's
    edges there are flat, so no edge-edge row (the vertex-face rows hold such a patch)."""
    lower = Body("lower", subdivided_box(1.0, 4), Material(1.0), fixed="z <= -0.3")
    upper = Body("upper", subdivided_box(0.5, 2), Material(1.0), fixed="z >= 0.8",
                 translation=(0.05, 0.1, 0.7))  # fmt: skip
    net = DynamicNetwork.from_meshes([lower, upper])
    contact = EdgeContact(net.topology.faces, net.topology.face_object)
    assert len(contact.rows(net.rest_positions, reach=0.2)[0]) == 0


@pytest.mark.parametrize("engine", ["vectorized", "object", "direct"])
def test_crossing_ridges_end_intersection_free(engine):
    """Every vertex outside, the ridges through each other: with the edge-edge rows the rounds
    and the direct solver end converged and certified with no crossing; without them nothing
    holds the edges (the run ends uncertified at once, 4 crossings)."""
    net = DynamicNetwork.from_meshes(crossing_ridges())
    result = dynnet.run(net, engine=engine, max_rounds=300)
    assert result.status == "converged", result.certificate.summary()
    assert result.certificate["edge_crossings"].value == 0
    assert result.extra_contacts["extra_contact_forces"].max() > 0
    assert certificate_of(state_from_run(result), result.eps1, result.eps2).passed
    if engine != "direct":
        scheduler = Scheduler(DynamicNetwork.from_meshes(crossing_ridges()), engine=engine)
        _no_edge_rows(scheduler)
        without = scheduler.run()
        assert without.status == "uncertified"
        assert without.certificate["edge_crossings"].value == 4


def test_the_certificate_needs_the_edge_rows_forces():
    """The edge-edge rows carry the load: leave them out of the state and the balance fails."""
    result = dynnet.run(DynamicNetwork.from_meshes(crossing_ridges()), engine="vectorized")
    state = state_from_run(result)
    assert certificate_of(state, result.eps1, result.eps2).passed
    for name in list(state):
        if name.startswith("extra_contact_"):
            del state[name]
    assert not certificate_of(state, result.eps1, result.eps2)["free_node_force"].passed


def test_engines_agree_round_by_round_with_edge_rows():
    """Invariant: with edge-edge rows (the crossing ridges), the vectorised engine's state equals
    the object engine's after every round."""
    from test_engine_equivalence import run_in_lockstep

    schedulers = [
        Scheduler(DynamicNetwork.from_meshes(crossing_ridges()), alpha=0.1, engine=engine,
                  max_rounds=15)
        for engine in ("object", "vectorized")
    ]  # fmt: skip
    run_in_lockstep(schedulers, 1.0, 1.0, rounds=15)
    rows, forces = schedulers[1].model.crease_state(schedulers[1].engine.correspondences)
    assert (forces[rows.faces < 0] > 0).any(), "no edge-edge row took a force: proves nothing"


def test_a_held_row_lasts_past_the_edges_end_and_then_is_released():
    """Hysteresis: a row with a force is held while its closest point stays within HOLD of the
    edge's end (its weights clipped to that end), and once past that it is kept, along its last
    normal, for its force to be released; a row without a force is neither."""
    net = DynamicNetwork.from_meshes(crossing_ridges())
    contact = EdgeContact(net.topology.faces, net.topology.face_object)
    P = net.rest_positions
    rows, _, _ = contact.rows(P, reach=0.2)
    key = rows.faces[0]
    upper = net.object_index == 1
    for beyond, held in ((0.5 * HOLD, True), (2 * HOLD, False)):
        # slide the upper box along its ridge (x; the crossed edge spans x 0 .. 0.5) until the
        # crossing (x = 0.25) lies ``beyond`` of that edge's length past its end at x = 0
        moved = P.copy()
        moved[upper, 0] += 0.25 + beyond * 0.5
        fresh, kept, source = contact.rows(moved, 0.2, rows, np.array([1.0]))
        assert (fresh.faces == key).any() == held
        if held:
            weights = np.abs(fresh.coefficients[fresh.faces == key][0, 2:])
            assert sorted(weights.tolist()) == [0.0, 1.0]  # clipped to the end
        else:
            assert kept.faces.tolist() == [key] and source.tolist() == [0]
            np.testing.assert_allclose(kept.normals, rows.normals)
        bare, bare_kept, _ = contact.rows(moved, 0.2, rows, np.array([0.0]))
        assert not (bare.faces == key).any() and not len(bare_kept)


@pytest.mark.parametrize("engine", ["vectorized", "direct"])
def test_sphere_pressed_twice_as_deep_into_an_edge_ends_intersection_free(engine):
    """sphere-into-edge@2x: before the edge-edge rows both engines stalled with 8 sphere edges over
    the cube's ridge crossing its edges (all vertices outside); now converged, certified."""
    result = dynnet.run(load_scenario("sphere-into-edge@2x").network(), engine=engine,
                        max_rounds=400)  # fmt: skip
    assert result.status == "converged", result.certificate.summary()
    assert result.certificate["edge_crossings"].value == 0


def test_explain_adds_up_on_the_nodes_of_an_edge_row():
    """explain on the four nodes of an edge-edge row: its signals sum to the engine's total
    force on the node, and the row's share comes from the other edge's nodes."""
    from dynnet.explain import explain

    scheduler = Scheduler(DynamicNetwork.from_meshes(crossing_ridges()), engine="vectorized")
    scheduler.initialise()
    for _ in range(3):
        scheduler.step()
    rows, forces = scheduler.model.crease_state(scheduler.engine.correspondences)
    edge = np.flatnonzero((rows.faces < 0) & (forces > 0))
    assert edge.size, "no edge-edge row with a force: the test would prove nothing"
    scheduler.engine.snapshot()
    total, _ = scheduler.engine.forces()
    objects = scheduler.network.object_index
    for node in rows.nodes[edge[0]].tolist():
        e = explain(scheduler, node)
        np.testing.assert_allclose(np.sum([s.vector for s in e.signals], axis=0), total[node],
                                   rtol=1e-10, atol=1e-13)  # fmt: skip
        assert all(objects[s.source] != objects[node] for s in e.signals if s.kind == "contact")


# two triangles meeting at a ridge along y (face 0 rising to it from -x), and a vertex above
TENT_X = np.array([[-1, -1, 0], [-1, 1, 0], [0, 0, 0.5], [0, -1, 0.5], [0.2, 0.1, 1.0]], float)
TENT = np.array([[0, 3, 2], [0, 2, 1]])


def _row(normal, face=0, vertex=4, gap=0.3):
    """One detector row of ``vertex`` on ``face`` of TENT (weights a third each), ``normal``."""
    from dynnet.collision.base import Correspondences

    return Correspondences.on_triangles([vertex], TENT[[face]], [[1 / 3, 1 / 3, 1 / 3]], [face],
                                        [normal], [gap])  # fmt: skip


def test_a_turned_normal_on_the_same_face_is_held_and_its_gap_measured_along_it():
    """hold_normals: the detector's normal turned by 10 degrees on the same face, with a force
    last round, gives way to last round's (turned) one, the gap along it at most the distance to
    the closest point; another face, no force, more than HOLD_ANGLE or two face normals (a
    contact inside a face follows the face) take the detector's."""
    from dynnet.contact.normals import HOLD_ANGLE, hold_normals

    a, b, c = TENT_X[TENT[0]]
    face = np.cross(b - a, c - a)
    face /= np.linalg.norm(face)

    def turned(degrees):  # the face normal turned about y
        r = trimesh.transformations.rotation_matrix(np.radians(degrees), [0, 1, 0])[:3, :3]
        return r @ face

    old, new = _row(turned(20)), _row(turned(10))
    held = hold_normals(new, old, np.array([1.0]), TENT_X)
    np.testing.assert_allclose(held.normals[0], old.normals[0])
    closest = TENT_X[TENT[0]].mean(axis=0)
    np.testing.assert_allclose(held.gaps[0], old.normals[0] @ (TENT_X[4] - closest))
    assert held.gaps[0] <= np.linalg.norm(TENT_X[4] - closest)
    for found, previous, force in (
        (_row(turned(10), face=1), old, 1.0),  # another face
        (new, old, 0.0),  # no force last round
        (_row(turned(20 + HOLD_ANGLE + 1)), old, 1.0),  # turned too far
        (_row(face), _row(turned(0.5)), 1.0),  # both (about) the face's own normal
    ):
        assert hold_normals(found, previous, np.array([force]), TENT_X) is found


def test_the_direct_solver_settles_where_the_smoothed_normal_flipped():
    """cylinder-across-edge@2x on the direct solver: the contacts' smoothed normals near the
    block's edge flip between two directions every outer iteration; with the held normals it
    converges, certified, in under half the iterations it needs without them (there only the
    relaxation ladder damps the flip: 71 against 187, measured). With the closest points as the
    detector gives them (``deep = "closest"``): the ray rule of deep overlaps redirects rows of
    this scene, and with it the direct solver stalls here (benchmarks/README.md, session 5)."""
    from dynnet.solve import direct

    closest = {"deep": "closest"}
    result = dynnet.run(load_scenario("cylinder-across-edge@2x").network(), engine="direct",
                        options=closest)  # fmt: skip
    assert result.status == "converged", result.certificate.summary()
    original = direct.hold_normals
    try:
        direct.hold_normals = lambda found, *arguments: found
        without = dynnet.run(load_scenario("cylinder-across-edge@2x").network(), engine="direct",
                             options=closest)  # fmt: skip
    finally:
        direct.hold_normals = original
    assert without.status == "stalled" or len(without.history) > 2 * len(result.history)
