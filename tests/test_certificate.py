"""The certificate (issue 10): an independent judge of every run's final state.

Each item is tested on states made to fail it, and on runs: "converged" implies a passing
certificate on every engine; a run whose own tolerances held but whose certificate failed ends
"uncertified"; scenes no round can resolve are refused at once; a run that stops improving ends
"stalled".
"""

from __future__ import annotations

import ast
import inspect
import json

import numpy as np
import pytest
import trimesh

import dynnet
from dynnet import certificate as certificate_package
from dynnet.certificate import ITEMS, certify
from dynnet.certificate import certificate as certificate_module
from dynnet.cli import EXIT_NOT_CONVERGED, main
from dynnet.errors import InputError
from dynnet.meshes import Body, subdivided_box, uv_sphere
from dynnet.testing import checks, scenes, state_from_run


def _two_cubes(shift: float, status=None) -> dict:
    """Two unit cubes (one object each), the second moved by ``shift`` along the diagonal."""
    box = trimesh.creation.box()
    v, f = np.asarray(box.vertices), np.asarray(box.faces)
    positions = np.r_[v, v + shift]
    return {
        "rest_positions": positions.copy(),
        "positions": positions,
        "status": np.ones(16, np.int64) if status is None else status,
        "object_index": np.repeat([0, 1], 8),
        "object_names": np.array(["a", "b"]),
        "faces": np.r_[f, f + 8],
        "face_object": np.repeat([0, 1], 12),
        "k": np.ones(2),
    }


def test_items_are_reported_in_order_and_pass_on_a_resting_state():
    cert = certify(_two_cubes(3.0), eps1=0.01, eps2=0.001)
    assert tuple(cert.items) == ITEMS
    assert cert.passed and not cert.failed()
    assert cert["edge_crossings"].value == 0 and cert["vertices_inside"].value == 0


def test_overlapping_bodies_fail_inside_and_crossings_with_where():
    cert = certify(_two_cubes(0.9), eps1=0.01, eps2=0.001)
    inside, crossings = cert["vertices_inside"], cert["edge_crossings"]
    assert not inside.passed and not crossings.passed and not cert.passed
    # the corner (-0.5,-0.5,-0.5) of b at (0.4, 0.4, 0.4) is 0.1 inside a, and a's corner
    # (0.5, 0.5, 0.5) is 0.1 inside b
    assert inside.value == pytest.approx(0.1)
    assert inside.details["inside"] == 2
    assert {inside.where["object"], inside.where["inside"]} == {"a", "b"}
    assert crossings.value > 0 and crossings.where["object"] in ("a", "b")
    assert crossings.details["intersection_volume"] == pytest.approx(0.1**3)
    summary = cert.summary()
    assert summary.startswith("not certified") and "vertices_inside" in summary


def test_a_vertex_inside_by_less_than_eps1_passes_that_item():
    cert = certify(_two_cubes(0.995), eps1=0.01, eps2=0.001)
    assert cert["vertices_inside"].passed
    assert cert["vertices_inside"].details["inside"] == 2  # counted, within the tolerance
    assert not cert["edge_crossings"].passed  # the surfaces still cross


def test_a_moved_fixed_node_fails_fixed_nodes():
    state = _two_cubes(3.0, status=np.r_[np.zeros(8, np.int64), np.ones(8, np.int64)])
    state["positions"] = state["positions"].copy()
    state["positions"][2] += 1e-9
    item = certify(state, 0.01, 0.001)["fixed_nodes"]
    assert (
        not item.passed
        and item.where["node"] == 2
        and item.value == pytest.approx(np.sqrt(3) * 1e-9)
    )


def test_free_node_force_is_recomputed_from_the_positions():
    """A stretched spring between a fixed and a mobile node: the force on the mobile node is
    ``K (d_fixed - d_mobile)`` (section 2.11), whatever the state says about forces."""
    state = checks.two_node_spring(k=2.0, stretch=(0.1, 0.0, 0.0))
    state = {k: np.asarray(v) for k, v in state.items()}
    item = certify(state, eps1=0.01, eps2=0.05)["free_node_force"]
    assert item.value == pytest.approx(0.2) and not item.passed and item.where["node"] == 1


def test_a_run_that_met_its_tolerances_but_leaves_crossings_is_uncertified():
    """margin = 0 leaves surface edges through faces (vertex contact only): the solver's own
    test holds, the certificate does not, and the run says so."""
    net = dynnet.DynamicNetwork.from_meshes(scenes.sphere_into_box())
    result = dynnet.run(net, engine="vectorized", options={"margin": 0.0}, max_rounds=2000)
    crossings = result.certificate["edge_crossings"]
    if crossings.value == 0:
        pytest.skip("this scene settled without crossings at margin 0")
    assert result.status == "uncertified" and not result.converged
    assert "edge_crossings" in result.certificate.summary()


@pytest.mark.parametrize("engine", ["object", "vectorized", "direct"])
def test_converged_implies_a_passing_certificate(engine):
    net = dynnet.DynamicNetwork.from_meshes(scenes.two_boxes())
    result = dynnet.run(net, engine=engine, max_rounds=2000)
    assert result.certificate is not None
    assert result.converged == (result.status == "converged")
    if result.converged:
        assert result.certificate.passed
    else:
        assert result.status in ("uncertified", "stalled", "max_rounds", "diverged")
    # and the certificate of the saved state says the same
    again = certify(state_from_run(result), result.eps1, result.eps2)
    assert again.passed == result.certificate.passed


def test_overlap_of_fixed_nodes_is_refused_at_once():
    bodies = [
        Body("a", subdivided_box(1.0, 3), dynnet.Material(1.0), fixed="all"),
        Body("b", subdivided_box(1.0, 3), dynnet.Material(1.0), fixed="all",
             translation=(0.1, 0.05, 0.8)),
    ]  # fmt: skip
    net = dynnet.DynamicNetwork.from_meshes(bodies)
    for engine in ("vectorized", "direct"):
        with pytest.raises(InputError, match="overlap where both are fixed") as error:
            dynnet.run(net, engine=engine)
        assert "'a'" in str(error.value) and "'b'" in str(error.value)


def test_a_body_wholly_inside_another_is_refused():
    bodies = [
        Body("big", subdivided_box(4.0, 4), dynnet.Material(1.0), fixed="z <= -1.9"),
        Body("small", uv_sphere(0.5, 8, 6), dynnet.Material(1.0)),
    ]
    net = dynnet.DynamicNetwork.from_meshes(bodies)
    with pytest.raises(InputError, match="'small' lies wholly inside object 'big'"):
        dynnet.run(net, engine="vectorized")


def test_a_run_that_stops_improving_ends_stalled():
    """With the paper's constant alpha above the stability limit the residual grows: after
    ``stall_rounds`` rounds without a 1 % improvement on its best the run ends "stalled"
    (unless it diverged first), long before max_rounds."""
    net = dynnet.DynamicNetwork.from_meshes(scenes.two_boxes())
    result = dynnet.run(net, engine="vectorized", options={"momentum": 0.0, "step": "schedule"},
                        alpha=0.9, max_rounds=5000, stall_rounds=20)  # fmt: skip
    assert result.status in ("stalled", "diverged")
    assert result.rounds < 5000
    if result.status == "stalled":
        merits = [max(r.max_penetration / result.eps1, r.max_force / result.eps2)
                  for r in result.history]  # fmt: skip
        best = int(np.argmin(merits))
        assert result.rounds - best >= 20


def test_stall_rounds_is_validated():
    net = dynnet.DynamicNetwork.from_meshes(scenes.two_boxes())
    with pytest.raises(InputError, match="stall_rounds"):
        dynnet.run(net, engine="vectorized", stall_rounds=0)


def test_report_json_carries_the_certificate_and_the_cli_exits_3_unless_converged(tmp_path):
    scenario = tmp_path / "boxes.toml"
    scenario.write_text(
        'name = "boxes"\nedge_rule = "faces"\n[solver]\noptions = { margin = 0.0 }\n'
        '[[objects]]\nname = "lower"\nmesh = { primitive = "box", edge = 1.0, divisions = 3 }\n'
        'material = { k = 1.0 }\nfixed = "z <= -0.4"\n'
        '[[objects]]\nname = "upper"\nmesh = { primitive = "box", edge = 1.0, divisions = 3 }\n'
        'translation = [0.1, 0.05, 0.8]\nmaterial = { k = 1.0 }\nfixed = "z >= 1.2"\n'
    )
    out = tmp_path / "out"
    status = main([
        "run", str(scenario), "--out", str(out), "--no-figures", "--quiet", "--require-converged"
    ])  # fmt: skip
    report = json.loads((out / "report.json").read_text())
    cert = report["certificate"]
    assert set(cert["items"]) == set(ITEMS)
    assert cert["passed"] == all(i["passed"] for i in cert["items"].values())
    assert report["converged"] == (report["status"] == "converged")
    assert (
        report["surface_crossings"]["edge_triangle_crossings"]
        == (cert["items"]["edge_crossings"]["value"])
    )
    assert status == (0 if report["converged"] else EXIT_NOT_CONVERGED)
    if report["status"] == "converged":
        assert cert["passed"]


def test_the_certificate_shares_no_code_with_the_solver():
    """Independence: neither the certificate nor its geometry imports the detector, the contact
    models, the engines, the scheduler, the direct solver, the formulas or the test checks."""
    forbidden = ("dynnet.collision", "dynnet.contact", "dynnet.solve.engines",
                 "dynnet.solve.scheduler",
                 "dynnet.solve.direct", "dynnet.formulas", "dynnet.testing")  # fmt: skip
    for module in (certificate_module, certificate_package.geometry):
        tree = ast.parse(inspect.getsource(module))
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            else:
                continue
            for name in names:
                assert not name.startswith(forbidden), f"{module.__name__} imports {name}"
