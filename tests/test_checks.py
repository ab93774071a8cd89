"""The independent checker (dynnet.testing.checks) and the scenes (dynnet.testing.scenes).

Hand-made states where the answer is known, the geometry kernels against libigl, and real
converged runs on which every check passes.
"""

from __future__ import annotations

import ast
import doctest
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh
from hypothesis import Phase, given, settings
from hypothesis import strategies as st

import dynnet
from dynnet import DynamicNetwork, Material
from dynnet.testing import checks, scenes
from dynnet.testing.checks.contacts import action_equals_reaction, contacts_closed
from dynnet.testing.checks.forces import (
    fixed_nodes_unmoved,
    forces,
    free_nodes_balanced,
    stiffness_matrix,
)
from dynnet.testing.checks.geometry import (
    point_mesh_distance,
    segments_cross_triangles,
    winding_numbers,
)
from dynnet.testing.checks.report import check_all
from dynnet.testing.checks.state import load_state, state_from_run, two_node_spring
from dynnet.testing.checks.surfaces import no_vertex_inside, surface_crossings

DOCS = Path(__file__).resolve().parents[1] / "docs"


# ------------------------------------------------------------------------------------------------
# independence


def test_checker_imports_no_engine_code():
    imported = set()
    sources = [p.read_text(encoding="utf-8") for p in Path(checks.__file__).parent.glob("*.py")]
    for node in (n for s in sources for n in ast.walk(ast.parse(s))):
        if isinstance(node, ast.Import):
            imported |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            imported.add(node.module)
    forbidden = {
        "dynnet.formulas",
        "dynnet.solve.engines",
        "dynnet.contact",
        "dynnet.solve.scheduler",
    }
    assert not {m for m in imported if any(m.startswith(f) for f in forbidden)}
    own = {m for m in imported if m.startswith(checks.__name__)}  # its own submodules
    assert {m for m in imported if m.startswith("dynnet")} - own <= {"dynnet.files.run_files"}


# ------------------------------------------------------------------------------------------------
# 1-2. fixed nodes, forces


def test_stiffness_matrix_by_hand_and_against_material():
    k, h = 2.0, 0.2
    by_hand = 2.0 / 0.72 * np.array([[0.8, 0.2, 0.2], [0.2, 0.8, 0.2], [0.2, 0.2, 0.8]])
    np.testing.assert_allclose(stiffness_matrix(k, h), by_hand, rtol=1e-15)
    np.testing.assert_allclose(stiffness_matrix(k, h), Material(k, h).K, rtol=1e-14)


def test_two_node_spring_known_force():
    stretch = np.array([0.1, -0.05, 0.02])
    state = two_node_spring(k=2.0, h=0.2, stretch=stretch, weight=0.5)
    f = forces(state)
    expected = -0.5 * (2.0 / 0.72) * np.array([[0.8, 0.2, 0.2], [0.2, 0.8, 0.2],
                                                [0.2, 0.2, 0.8]]) @ stretch  # fmt: skip
    np.testing.assert_allclose(f.total[1], expected, rtol=1e-14)
    np.testing.assert_allclose(f.total[0], -expected, rtol=1e-14)  # both directions, same w
    assert not f.contact.any() and not f.external.any()
    r = free_nodes_balanced(state, eps2=1e-3)
    assert not r.ok and r.worst == 1
    assert r.value == pytest.approx(np.linalg.norm(expected), rel=1e-14)
    with pytest.raises(AssertionError, match=r"node 1 .*max \|F\| = |max \|F\| = .* at node 1"):
        checks.assert_free_nodes_balanced(state, eps2=1e-3)
    assert free_nodes_balanced(two_node_spring(stretch=(0, 0, 0))).ok


def test_external_input_balances_the_spring():
    state = two_node_spring(k=1.0, stretch=(0.1, 0, 0))
    state["external_input"] = np.array([[0.0, 0, 0], [0.1, 0, 0]])  # pulls node 1 out
    assert free_nodes_balanced(state, eps2=1e-12).ok
    np.testing.assert_allclose(forces(state).total[1], 0.0, atol=1e-15)


def test_chain_internal_forces_both_directions():
    # 0 (fixed) - 1 - 2 (fixed); node 1 moved by u: two springs pull it back, 2 k u
    P = np.array([[0.0, 0, 0], [1.0, 0, 0], [2.0, 0, 0]])
    x = P.copy()
    x[1, 1] = 0.3
    state = {**two_node_spring(), "rest_positions": P, "positions": x,
             "status": np.array([0, 1, 0]), "object_index": np.zeros(3, int),
             "internal_edges": np.array([[0, 1], [1, 2]]), "internal_weights": np.ones(2),
             "external_input": np.zeros((3, 3)), "k": np.array([3.0])}  # fmt: skip
    f = forces(state).total
    np.testing.assert_allclose(f, [[0, 0.9, 0], [0, -1.8, 0], [0, 0.9, 0]], atol=1e-15)


def test_fixed_node_moved_flagged():
    state = two_node_spring()
    assert fixed_nodes_unmoved(state).ok
    state["positions"] = state["positions"].copy()
    state["positions"][0, 2] += 1e-13
    r = fixed_nodes_unmoved(state)
    assert not r.ok and r.worst == 0 and r.value == pytest.approx(1e-13)
    with pytest.raises(AssertionError, match=r"node 0 moved by 1e-13"):
        checks.assert_fixed_nodes_unmoved(state)
    state["positions"][0, 2] = np.nan
    assert not fixed_nodes_unmoved(state).ok


# ------------------------------------------------------------------------------------------------
# 3. action = reaction, contact forces


def _contact_state(lam=0.3, k_a=1.0, k_b=2.0):
    """Object A: anchor 0 (fixed) and vertex 1 touching object B's triangle (2, 3, 4), each corner
    tied to a fixed anchor (5, 6, 7) above it. Balanced by construction: the contact force
    lambda n (n = -z, B's outward normal) on 1, -beta lambda n on the corners."""
    tri = np.array([[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [0.0, 1.0, 0.0]])
    beta = np.array([0.25, 0.35, 0.40])
    v = beta @ tri  # the contact point, inside the triangle
    n = np.array([0.0, 0.0, -1.0])
    x = np.vstack([v + [0, 0, -1.0], v, tri, tri + [0, 0, 1.0]])
    P = x.copy()
    P[1] -= lam / k_a * n  # the vertex was pushed out of B: rest inside B
    P[2:5] -= (beta[:, None] * lam / k_b) * -n  # corners pushed up by beta lambda
    return {
        "rest_positions": P, "positions": x,
        "status": np.array([0, 1, 1, 1, 1, 0, 0, 0]),
        "object_index": np.array([0, 0, 1, 1, 1, 1, 1, 1]),
        "k": np.array([k_a, k_b]), "h": np.zeros(2),
        "internal_edges": np.array([[0, 1], [2, 5], [3, 6], [4, 7]]),
        "internal_weights": np.ones(4),
        "correspondences": np.array([[1, 2], [1, 3], [1, 4]]),
        "correspondence_weights": beta.copy(),
        "faces": np.zeros((0, 3), int), "face_object": np.zeros(0, int),
        "external_input": np.zeros((8, 3)),
        "contact_vertices": np.array([1]), "contact_forces": np.array([lam]),
        "contact_normals": n[None, :].copy(),
    }  # fmt: skip


def test_balanced_contact_passes_everything():
    state = _contact_state()
    f = forces(state)
    np.testing.assert_allclose(f.total, np.where(state["status"][:, None] == 1, 0.0, f.total),
                               atol=1e-15)  # fmt: skip
    np.testing.assert_allclose(f.contact.sum(axis=0), 0.0, atol=1e-15)
    np.testing.assert_allclose(f.contact[1], [0, 0, -0.3])
    for r in (free_nodes_balanced(state, 1e-12), action_equals_reaction(state),
              contacts_closed(state), fixed_nodes_unmoved(state)):  # fmt: skip
        assert r.ok, r
    r = action_equals_reaction(state)
    assert r.applicable and r.value == pytest.approx(0.0, abs=1e-12)
    pair = r.details["pairs"][0]
    np.testing.assert_allclose(pair["sum_a"], [0, 0, 0.3], atol=1e-14)
    np.testing.assert_allclose(pair["sum_b"], [0, 0, -0.3], atol=1e-14)


def test_contact_forces_that_do_not_cancel_are_flagged():
    state = _contact_state()
    state["correspondence_weights"] = state["correspondence_weights"] * 0.8  # sums to 0.8
    r = action_equals_reaction(state)
    assert not r.ok and r.worst == 1
    assert r.details["contact_residual"] == pytest.approx(0.2 * 0.3)
    with pytest.raises(AssertionError, match="contact force sums: max 0.06 at vertex 1"):
        checks.assert_action_equals_reaction(state)
    negative = _contact_state()
    negative["contact_forces"] = np.array([-0.3])
    r = action_equals_reaction(negative)
    assert not r.ok and r.details["negative_forces"] == [1]


def test_internal_forces_that_do_not_match_across_the_contact_are_flagged():
    state = _contact_state()
    # without contact forces (the paper's transmitted contact): only the internal forces count
    for key in ("contact_vertices", "contact_forces", "contact_normals"):
        del state[key]
    assert action_equals_reaction(state).ok
    state["k"] = np.array([1.0, 3.0])  # B's springs 1.5 x stiffer: B's side carries 0.45
    r = action_equals_reaction(state)
    assert not r.ok and r.value == pytest.approx(0.15 / 0.45)
    assert r.worst in (2, 3, 4)
    # one side fixed: not applicable
    state["status"] = np.array([0, 1, 0, 0, 0, 0, 0, 0])
    r = action_equals_reaction(state)
    assert r.ok and not r.applicable and "one side fixed" in r.message


def test_open_contact_carrying_force_is_flagged():
    state = _contact_state()
    state["positions"] = state["positions"].copy()
    state["positions"][1, 2] -= 0.05  # the vertex moved away from the triangle: gap 0.05
    r = contacts_closed(state, tolerance=0.01)
    assert not r.ok and r.worst == 1 and r.value == pytest.approx(0.05)
    # held at a margin of 0.05 (state "contact_margin", from the run's option): closed at it,
    # and a contact that touches now is 0.05 off it
    held = dict(state, contact_margin=np.array(0.05))
    r = contacts_closed(held, tolerance=0.01)
    assert r.ok and r.value == pytest.approx(0.0, abs=1e-12) and "margin 0.05" in r.message
    r = contacts_closed(dict(_contact_state(), contact_margin=np.array(0.05)), tolerance=0.01)
    assert not r.ok and r.value == pytest.approx(0.05)


# ------------------------------------------------------------------------------------------------
# 4. geometry kernels, inside test


def test_winding_numbers_match_libigl():
    igl = pytest.importorskip("igl")
    rng = np.random.default_rng(1)
    sphere = dynnet.meshes.uv_sphere(1.0, 9, 6)
    V, F = np.asarray(sphere.vertices), np.asarray(sphere.faces)
    V = V @ np.diag([1.0, 0.7, 1.3]) + [0.2, 0, 0]
    q = rng.uniform(-1.5, 1.5, (400, 3))
    np.testing.assert_allclose(winding_numbers(q, V, F), igl.winding_number(V, F, q), atol=1e-10)
    d, f, x = point_mesh_distance(q, V, F)
    d_igl = np.sqrt(igl.point_mesh_squared_distance(q, V, F)[0])
    np.testing.assert_allclose(d, d_igl, atol=1e-10)
    np.testing.assert_allclose(np.linalg.norm(x - q, axis=1), d, atol=1e-12)


def test_point_triangle_distance_regions():
    a, b, c = np.array([0.0, 0, 0]), np.array([1.0, 0, 0]), np.array([0.0, 1, 0])
    V, F = np.stack([a, b, c]), np.array([[0, 1, 2]])
    cases = {  # point: distance (face, edge and vertex regions)
        (0.2, 0.2, 0.5): 0.5, (-1.0, -1.0, 0.0): np.sqrt(2), (2.0, 0.0, 0.0): 1.0,
        (0.5, -0.3, 0.4): 0.5, (1.0, 1.0, 0.0): np.sqrt(0.5), (-0.2, 0.5, 0.0): 0.2,
        (0.0, 3.0, 0.0): 2.0,
    }  # fmt: skip
    q = np.array(list(cases))
    np.testing.assert_allclose(point_mesh_distance(q, V, F)[0], list(cases.values()), atol=1e-14)


def _box_and_probe(probe):
    """Object 0: a box [-1, 1]^3 (fixed); object 1: a small tetrahedron with vertex 8 at probe."""
    box = trimesh.creation.box(extents=(2.0, 2.0, 2.0))
    tet = np.array([probe, probe + [0.2, 0, 0.3], probe + [0, 0.2, 0.3], probe + [0.2, 0.2, 0.3]])
    tet_faces = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]) + 8
    x = np.vstack([box.vertices, tet])
    faces = np.vstack([box.faces, tet_faces])
    edges = np.unique(np.sort(np.vstack([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]),
                              axis=1), axis=0)  # fmt: skip
    return {
        "rest_positions": x, "positions": x.copy(),
        "status": np.r_[np.zeros(8, int), np.ones(4, int)],
        "object_index": np.r_[np.zeros(8, int), np.ones(4, int)],
        "k": np.ones(2), "h": np.zeros(2), "internal_edges": edges,
        "internal_weights": np.ones(len(edges)),
        "correspondences": np.zeros((0, 2), int), "correspondence_weights": np.zeros(0),
        "faces": faces, "face_object": np.r_[np.zeros(12, int), np.ones(4, int)],
        "external_input": np.zeros((12, 3)),
    }  # fmt: skip


def test_vertex_inside_a_box_detected_with_its_depth():
    state = _box_and_probe(np.array([0.3, 0.2, 0.9]))  # 0.1 below the top face z = 1
    r = no_vertex_inside(state, tolerance=0.02)
    assert not r.ok and r.worst == 8
    assert r.value == pytest.approx(0.1, abs=1e-12)
    assert r.details["inside"] == 1
    with pytest.raises(AssertionError, match="node 8 of object 1 inside object 0, depth 0.1"):
        checks.assert_no_vertex_inside(state, tolerance=0.02)
    assert no_vertex_inside(state, tolerance=0.11).ok
    # just outside: not inside; deep in the middle: depth 0.75 (to the faces x = 1 ... z = 1)
    assert no_vertex_inside(_box_and_probe(np.array([0.3, 0.2, 1.01]))).value == 0.0
    deep = no_vertex_inside(_box_and_probe(np.array([0.1, 0.25, 0.0])))
    assert deep.worst == 8 and deep.value == pytest.approx(0.75, abs=1e-12)
    nan = _box_and_probe(np.array([0.3, 0.2, 1.5]))
    nan["positions"][9] = np.nan  # a diverged run: never "nothing inside"
    r = no_vertex_inside(nan)
    assert not r.ok and r.worst == 9


# ------------------------------------------------------------------------------------------------
# 5. surface crossings


def test_segments_cross_triangles():
    a, b, c = (np.array([[0.0, 0, 0]]), np.array([[1.0, 0, 0]]), np.array([[0.0, 1, 0]]))
    p0 = np.array([[0.2, 0.2, -1.0], [0.2, 0.2, 0.5], [2.0, 2.0, -1.0], [0.2, 0.2, 0.0]])
    p1 = np.array([[0.2, 0.2, 1.0], [0.2, 0.2, 1.0], [2.0, 2.0, 1.0], [0.2, 0.2, 1.0]])
    got = segments_cross_triangles(p0, p1, *(np.repeat(u, 4, axis=0) for u in (a, b, c)))
    assert got.tolist() == [True, False, False, False]  # through; above; beside; touching


@pytest.mark.parametrize("offset", [1e3, 1e6, -3e6])
def test_segments_cross_triangles_is_translation_invariant(offset):
    """A rigid translation of the whole scene changes no verdict: the tolerance follows the
    pairs' extent, not their distance from the origin."""
    a, b, c = (np.array([[0.0, 0, 0]]), np.array([[1.0, 0, 0]]), np.array([[0.0, 1, 0]]))
    p0 = np.array([[0.2, 0.2, -1.0], [0.2, 0.2, 0.5], [2.0, 2.0, -1.0], [0.3, 0.3, -0.01]])
    p1 = np.array([[0.2, 0.2, 1.0], [0.2, 0.2, 1.0], [2.0, 2.0, 1.0], [0.3, 0.3, 0.01]])
    tri = [np.repeat(u, 4, axis=0) for u in (a, b, c)]
    near = segments_cross_triangles(p0, p1, *tri)
    shift = np.full(3, offset)
    far = segments_cross_triangles(p0 + shift, p1 + shift, *(u + shift for u in tri))
    assert near.tolist() == [True, False, False, True] and far.tolist() == near.tolist()


def _two_cubes(offset):
    cube = trimesh.creation.box()
    x = np.vstack([cube.vertices, cube.vertices + offset])
    faces = np.vstack([cube.faces, cube.faces + 8])
    state = _box_and_probe(np.zeros(3))
    state.update({
        "rest_positions": x, "positions": x.copy(), "status": np.ones(16, int),
        "object_index": np.r_[np.zeros(8, int), np.ones(8, int)], "faces": faces,
        "face_object": np.r_[np.zeros(12, int), np.ones(12, int)],
        "external_input": np.zeros((16, 3)),
        "internal_edges": np.array([[0, 1], [8, 9]]), "internal_weights": np.ones(2),
    })  # fmt: skip
    return state


def test_surface_crossings_and_volume_of_overlapping_cubes():
    state = _two_cubes(np.array([0.3, 0.4, 0.45]))
    r = surface_crossings(state)
    assert r.ok and r.tolerance is None  # informational by default
    # count against all pairs, both ways, without the broad phase
    S = checks._S(state)
    total = 0
    for a, b in ((0, 1), (1, 0)):
        Va, Fa, _ = S.object_mesh(a)
        Vb, Fb, _ = S.object_mesh(b)
        E = checks._surface_edges(Fa)
        ei, ti = (g.ravel() for g in np.meshgrid(np.arange(len(E)), np.arange(len(Fb)),
                                                 indexing="ij"))  # fmt: skip
        total += segments_cross_triangles(Va[E[ei, 0]], Va[E[ei, 1]], *(Vb[Fb[ti, m]]
                                          for m in range(3))).sum()  # fmt: skip
    assert r.value == total and total >= 6  # at least the 3 + 3 cube edges at the corners
    assert r.details["examples"]
    pytest.importorskip("manifold3d")
    assert r.details["volume"] == pytest.approx(0.7 * 0.6 * 0.55, rel=1e-9)
    with pytest.raises(AssertionError, match="edge-triangle crossings"):
        checks.assert_no_surface_crossings(state)
    apart = surface_crossings(_two_cubes(np.array([1.5, 0, 0])), max_crossings=0, max_volume=0)
    assert apart.ok and apart.value == 0 and apart.details["volume"] == 0.0


def test_volume_is_none_without_manifold3d(monkeypatch):
    monkeypatch.setitem(sys.modules, "manifold3d", None)  # makes the import fail
    r = surface_crossings(_two_cubes(np.array([0.3, 0.4, 0.45])))
    assert r.details["volume"] is None and "manifold3d missing" in r.message


# ------------------------------------------------------------------------------------------------
# 6. real runs: every check passes


@pytest.fixture(scope="module")
def converged_boxes():
    net = DynamicNetwork.from_meshes(scenes.two_boxes(divisions=2))
    result = dynnet.run(net, max_rounds=500)  # default mode "converging", object engine
    assert result.converged, result.status
    return result


def test_converged_run_passes_all_checks(converged_boxes):
    report = checks.assert_all(converged_boxes)
    assert report["action_equals_reaction"].applicable
    assert report["free_nodes_balanced"].value < report.eps2
    assert report["no_vertex_inside"].value < report.eps1
    text = str(report)
    for name in ("fixed_nodes_unmoved", "free_nodes_balanced", "action_equals_reaction",
                 "no_vertex_inside", "surface_crossings", "all checks passed"):  # fmt: skip
        assert name in text
    assert report.as_dict()["ok"] is True


def test_saved_state_round_trip(converged_boxes, tmp_path):
    arrays = state_from_run(converged_boxes)
    assert {"contact_vertices", "contact_forces", "contact_normals"} <= set(arrays)
    np.savez_compressed(tmp_path / "state.npz", **arrays)
    loaded = load_state(tmp_path)
    assert set(loaded) == set(arrays)
    assert check_all(loaded).ok
    # a results directory written by dynnet.files.results (contact forces in it or not)
    from dynnet.files.results import write_results

    out = write_results(converged_boxes, None, tmp_path / "run", 0.0, figures=False)
    state = load_state(out)
    if "contact_vertices" in state:
        assert check_all(state).ok
    else:  # without the contact forces only the nodes that touch nothing can be balanced
        report = check_all(state, over="free")
        assert report["free_nodes_balanced"].ok and report["no_vertex_inside"].ok


def test_a_broken_state_fails_with_a_readable_table(converged_boxes):
    arrays = state_from_run(converged_boxes)
    arrays["positions"] = arrays["positions"].copy()
    mobile = np.flatnonzero(arrays["status"] == 1)
    arrays["positions"][mobile[3]] += [0.0, 0.0, 0.05]
    report = check_all(arrays)
    assert not report.ok and report["free_nodes_balanced"].worst is not None
    assert "FAILED" in str(report)
    with pytest.raises(AssertionError, match="free_nodes_balanced"):
        checks.assert_all(arrays)


def test_vectorized_engine_three_objects_pass():
    net = DynamicNetwork.from_meshes(scenes.three_objects())
    result = dynnet.run(net, max_rounds=500, engine="vectorized")
    assert result.converged
    report = check_all(result)
    assert report.ok, str(report)
    assert sum(p["applicable"] for p in report["action_equals_reaction"].details["pairs"]) == 2


def test_rigid_sphere_action_reaction_compares_the_contact_forces_on_the_held_side():
    """Figure 7's rigid sphere: its nodes are all fixed, so its side of the contact counts by
    the contact forces it takes (its support's reaction is unknown), the cube's by its elastic
    load; the two cancel."""
    net = DynamicNetwork.from_meshes(scenes.sphere_into_box(rigid_sphere=True))
    result = dynnet.run(net, max_rounds=500, engine="vectorized")
    report = check_all(result)
    assert report.ok, str(report)
    r = report["action_equals_reaction"]
    assert r.applicable and r.value < 0.01
    assert result.certificate["third_law"].passed


# no shrinking: each example is a run; a failure prints its example and the checker's table
@settings(max_examples=6, phases=(Phase.explicit, Phase.reuse, Phase.generate))
@given(scenes.penetrating_scenes())
def test_property_converged_runs_pass_the_checker(bodies):
    net = DynamicNetwork.from_meshes(bodies)
    assert net.n_nodes <= 300
    result = dynnet.run(net, max_rounds=500, engine="vectorized")
    report = check_all(result)
    # converged means certified; the checks (a second, independent judge) must agree with it
    assert result.converged == (result.certificate.passed and result.status == "converged")
    if result.converged:
        assert report.ok, str(report)
    else:
        assert result.status in ("uncertified", "stalled", "max_rounds", "diverged")
        assert result.status != "uncertified" or not result.certificate.passed


# ------------------------------------------------------------------------------------------------
# scenes and strategies


@pytest.mark.parametrize("make", [scenes.two_boxes, scenes.sphere_into_box, scenes.three_objects])
def test_fixed_scenes_are_small_and_penetrating(make):
    bodies = make()
    net = DynamicNetwork.from_meshes(bodies)
    assert net.n_nodes <= 300
    rest = state_from_rest(net)
    r = no_vertex_inside(rest)
    assert not r.ok and r.details["inside"] > 0


def state_from_rest(net):
    n = net.n_nodes
    return {
        "rest_positions": net.rest_positions, "positions": net.rest_positions.copy(),
        "status": net.status, "object_index": net.object_index, "k": net.k, "h": net.h,
        "internal_edges": net.internal_edges, "internal_weights": np.ones(len(net.internal_edges)),
        "correspondences": np.zeros((0, 2), int), "correspondence_weights": np.zeros(0),
        "faces": net.faces, "face_object": net.face_object, "external_input": np.zeros((n, 3)),
    }  # fmt: skip


@settings(max_examples=15)
@given(scenes.penetrating_scenes())
def test_penetrating_scenes_penetrate(bodies):
    assert 2 <= len(bodies) <= 3
    for body in bodies:
        assert 0.5 <= body.material.k <= 5 and -0.3 <= body.material.h <= 0.45
        assert body.mesh.is_watertight
    net = DynamicNetwork.from_meshes(bodies)
    assert net.n_nodes <= 300
    assert (net.status == 0).any() and (net.status == 1).any()
    assert not no_vertex_inside(state_from_rest(net)).ok


@settings(max_examples=25)
@given(scenes.meshes(), st.floats(0.0, 1.0))
def test_meshes_are_closed_and_outward(mesh, t):
    assert mesh.is_watertight and mesh.volume > 0 and len(mesh.vertices) <= 400
    V, F = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    inside = (1 - t) * V.mean(axis=0) + t * 0.5 * (V[F[0, 0]] + V.mean(axis=0))  # convex shapes
    far = V.max(axis=0) + 1.0
    np.testing.assert_allclose(winding_numbers(np.stack([inside, far]), V, F), [1.0, 0.0],
                               atol=1e-9)  # fmt: skip


# ------------------------------------------------------------------------------------------------
# the doc page's example runs


def test_docs_testing_page_runs():
    failures, tried = doctest.testfile(
        str(DOCS / "testing.md"), module_relative=False,
        optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE,
    )  # fmt: skip
    assert tried > 0 and failures == 0
