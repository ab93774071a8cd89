"""The crease rows and persisting rows of the force contact (dynnet.contact.creases)."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

import dynnet
from dynnet import DynamicNetwork, Material, Scheduler
from dynnet.collision.base import Correspondences
from dynnet.contact.creases import ContactRows, carry, crease_rows, persisting_rows
from dynnet.meshes import Body, subdivided_box
from dynnet.scenarios import load_scenario
from dynnet.testing import certificate_of
from dynnet.testing.checks.state import state_from_run

# A valley: two triangles meeting along the y axis, each rising 0.3 per unit away from it (a
# concave crease, seen from above), and a ridge: the same turned upside down (convex).
VALLEY = np.array([[0, -1, 0], [0, 1, 0], [-1, 0, 0.3], [1, 0, 0.3], [0.05, 0, 0.4]], float)
FACES = np.array([[0, 1, 2], [1, 0, 3]])


def _row_on(face: int, positions, vertex: int = 4) -> Correspondences:
    """The detector's row of ``vertex`` on ``face`` (its projection), as the detector gives it."""
    a, b, c = positions[FACES[face]]
    normal = np.cross(b - a, c - a)
    normal /= np.linalg.norm(normal)
    x = positions[vertex]
    gap = float(normal @ (x - a))
    p = x - gap * normal
    T = np.stack([b - a, c - a], axis=1)
    v, w = np.linalg.lstsq(T, p - a, rcond=None)[0]
    return Correspondences.on_triangles([vertex], FACES[[face]], [[1 - v - w, v, w]], [face],
                                        [normal], [gap])  # fmt: skip


def test_a_vertex_above_a_valley_gets_a_row_on_the_other_side_too():
    """The vertex just off the valley's bisector, on face 1's side: its detector row is on face
    1, and face 0 (concave against it, the projection inside it, within reach) gets a row."""
    found = _row_on(1, VALLEY)
    assert found.normals[0] @ [0, 0, 1] > 0  # outward: up
    rows = crease_rows(VALLEY, FACES, found, reach=1.0)
    assert rows.faces.tolist() == [0]
    assert rows.nodes[0].tolist() == [4, 0, 1, 2]
    a = VALLEY[0]
    normal = np.cross(VALLEY[1] - a, VALLEY[2] - a)
    normal /= np.linalg.norm(normal)
    np.testing.assert_allclose(rows.normals[0], normal)
    np.testing.assert_allclose(rows.gaps[0], normal @ (VALLEY[4] - a))
    # the weights put the row's point on the face's plane, below the vertex along its normal
    point = -(rows.coefficients[0, 1:] @ VALLEY[FACES[0]])
    np.testing.assert_allclose(VALLEY[4] - point, rows.gaps[0] * normal, atol=1e-12)
    # out of reach: no row
    assert len(crease_rows(VALLEY, FACES, found, reach=0.1)) == 0


def test_a_ridge_gives_no_crease_row():
    """Over a convex edge the outside is the union of the faces' outsides: one row suffices."""
    ridge = VALLEY * [1, 1, -1] + [0, 0, 0.5]  # the faces fall away from the y axis
    ridge[4] = [0.05, 0.0, 0.6]
    found = Correspondences.on_triangles([4], FACES[[1]], [[0.5, 0.25, 0.25]], [1], [[0, 0, 1.0]],
                                         [0.1])  # fmt: skip
    assert len(crease_rows(ridge, FACES, found, reach=10.0)) == 0


def test_a_vertex_that_left_the_band_keeps_its_force_until_its_gap_is_open():
    """A row with force 2 whose vertex has no row now persists on the same face, its gap along
    that face's normal; with that gap below the margin it does not (its force is released)."""
    found = _row_on(1, VALLEY)
    previous = ContactRows.of(found)
    _, left = carry(previous, np.array([2.0]), 1, ContactRows.empty(), 0, len(FACES))
    assert left.tolist() == [0]
    kept, rows = persisting_rows(VALLEY, FACES, previous.take(left), margin=0.05)
    assert kept.tolist() == [0] and rows.faces.tolist() == [1]
    np.testing.assert_allclose(rows.gaps, found.gaps)
    assert len(persisting_rows(VALLEY, FACES, previous.take(left), margin=1.0)[1]) == 0
    # a vertex that still has a row (here on the other face) hands the force to it instead
    other = ContactRows.of(_row_on(0, VALLEY))
    carried, left = carry(previous, np.array([2.0]), 1, other, 1, len(FACES))
    assert carried.tolist() == [2.0] and left.size == 0


def _rounds(name: str, creases: bool, max_rounds: int):
    net = load_scenario(name).network()
    scheduler = Scheduler(net, engine="vectorized", max_rounds=max_rounds)
    if not creases:
        scheduler.model.creases = None
    return scheduler.run()


def test_a_deep_edge_into_a_face_converges_certified_with_crease_rows(monkeypatch):
    """block-edge-into-face@2x: the wedge's edge vertices sit in the dents they press. With one
    row per vertex (and the mode's momentum throughout) the rounds cycle (measured: period 3,
    max force 0.88 / 3.50 / 2.78) and stall; with the default rules they converge, the crease
    rows carry load in the final state, and the certificate (recomputed from the saved arrays
    too) passes with their forces counted."""
    result = _rounds("block-edge-into-face@2x", True, 600)
    assert result.status == "converged", result.certificate.summary()
    assert result.extra_contacts["extra_contact_forces"].max() > 0
    assert certificate_of(state_from_run(result), result.eps1, result.eps2).passed
    monkeypatch.setattr("dynnet.solve.scheduler.DAMP_ROUNDS", 10**9)
    without = _rounds("block-edge-into-face@2x", False, 600)
    assert without.status != "converged"


def test_without_the_crease_forces_the_certificate_fails():
    """The crease rows carry real load: leave them out of the state and the balance fails."""
    result = _rounds("block-edge-into-face@2x", True, 600)
    state = state_from_run(result)
    assert certificate_of(state, result.eps1, result.eps2).passed
    for name in list(state):
        if name.startswith("extra_contact_"):
            del state[name]
    assert not certificate_of(state, result.eps1, result.eps2)["free_node_force"].passed


@pytest.mark.parametrize("name", ["box-corner-into-sphere@3x", "block-edge-into-face@3x"])
def test_deep_corner_and_edge_scenes_converge_certified_on_the_direct_solver(name):
    """A box corner 3x deep into a sphere and a block edge 3x deep into a face: the direct
    solver's outer iterations settle with the crease rows, certified."""
    result = dynnet.run(load_scenario(name).network(), engine="direct", max_rounds=300)
    assert result.status == "converged", result.certificate.summary()
    assert certificate_of(state_from_run(result), result.eps1, result.eps2).passed


def test_engines_agree_round_by_round_where_crease_rows_appear():
    """Invariant: with crease and persisting rows (a box standing on its edge pressed into a
    box's face), the vectorised engine's state equals the object engine's after every round."""
    from test_engine_equivalence import run_in_lockstep

    def bodies():
        lower = Body("lower", subdivided_box(1.0, 2), Material(1.0), fixed="z <= -0.25")
        wedge = subdivided_box(0.6, 2)
        wedge.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 4, [0, 1, 0]))
        upper = Body("upper", wedge, Material(1.5), fixed="z >= 1.1",
                     translation=(0.03, 0.02, 0.82))  # fmt: skip
        return [lower, upper]

    schedulers = [
        Scheduler(DynamicNetwork.from_meshes(bodies()), alpha=0.1, engine=engine, max_rounds=12)
        for engine in ("object", "vectorized")
    ]  # fmt: skip
    seen = []
    schedulers[1].step = _recording(schedulers[1], seen)
    run_in_lockstep(schedulers, 1.0, 1.5, rounds=12)
    assert max(seen) > 0, "the scene never made a crease row: the test would prove nothing"


def _recording(scheduler, seen):
    step = scheduler.step

    def recorded():
        going = step()
        seen.append(len(scheduler.model.crease_state(scheduler.engine.correspondences)[0]))
        return going

    return recorded


def test_a_stagnating_run_halves_its_momentum_and_step_and_leaves_the_cycle():
    """Without crease rows block-edge-into-face@2x cycles; 50 rounds without a 1 % improvement
    halve the momentum (0.7 -> 0.35) and the step with it by (1 + 0.35) / (1 + 0.7), the stability
    limit's factor, and the run then converges; a run that keeps improving keeps its step."""
    result = _rounds("block-edge-into-face@2x", False, 600)
    alphas = np.array([r.alpha for r in result.history[:-1]])
    first = alphas[0]
    assert result.status == "converged", result.certificate.summary()
    assert np.isclose(alphas, first * 1.35 / 1.7, rtol=1e-12).any()
    assert result.settings["momentum"] == 0.7  # the mode's, as asked
    steady = _rounds("block-edge-into-face", True, 600)
    assert steady.status == "converged"
    assert np.all([r.alpha == steady.history[0].alpha for r in steady.history[:-1]])


def test_a_kept_row_loses_at_least_half_its_force_each_round():
    """box-corner-into-sphere@2x, the corner pushed out of the band: the rows of a vertex with no
    detector row (kept for their force) lose at least RELEASE of it from one round to the next."""
    from dynnet.contact.force import RELEASE

    net = load_scenario("box-corner-into-sphere@2x").network()
    scheduler = Scheduler(net, engine="vectorized", max_rounds=80)
    scheduler.initialise()
    n_faces = len(net.topology.faces)
    seen, previous = 0, {}
    while scheduler.step():
        corr = scheduler.engine.correspondences
        rows, forces = scheduler.model.crease_state(corr)
        kept = (rows.faces >= 0) & ~np.isin(rows.vertices, corr.vertices)  # edge-edge: own rule
        now = dict(zip(rows.keys(n_faces)[kept].tolist(), forces[kept].tolist(), strict=True))
        for key, force in now.items():
            if key in previous:
                assert force <= (1 - RELEASE) * previous[key] + 1e-12
                seen += 1
        previous = now
    assert seen > 0, "no row was kept two rounds running: the test would prove nothing"
