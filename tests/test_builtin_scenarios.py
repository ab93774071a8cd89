"""Every built-in scenario, end to end: it loads, has the documented size, converges in the
default mode (``converging``) with run()'s default tolerances, and the results that
:func:`dynnet.files.results.write_results` puts on disk pass the independent checker
(:func:`dynnet.testing.check_all`: fixed nodes unmoved, free nodes balanced, action = reaction,
contacts closed, no vertex inside another body; surface crossings are only reported).

The per-scenario figures of docs/scenarios.md come from the same runs
(``python -m pytest tests/test_builtin_scenarios.py -s`` prints them). Scenarios that take more
than ~5 s are marked ``slow`` (``-m "not slow"`` skips them).
"""

from __future__ import annotations

import re
import time
from pathlib import Path

import numpy as np
import pytest

from dynnet.files.results import read_results, write_results
from dynnet.scenarios import builtin_scenarios, load_scenario, parse_scenario
from dynnet.testing import check_all, load_state

DOCS = Path(__file__).resolve().parent.parent / "docs" / "scenarios.md"

#: name -> nodes per object, in node order (surface vertices + interior points)
EXPECTED = {
    "paper": {"sphere": 1026 + 160, "cube": 1538 + 512},
    "paper-rigid-sphere": {"sphere": 1026 + 160, "cube": 1538 + 512},
    "two-spheres": {"large": 482 + 192, "small": 266 + 56},
    "sphere-into-edge": {"sphere": 266 + 56, "cube": 866 + 512},
    "sphere-into-corner": {"sphere": 266 + 56, "cube": 866 + 512},
    "three-objects": {"lower": 386 + 64, "ball": 266 + 56, "upper": 386 + 64},
    "mixed-materials": {"ball": 266 + 56, "block": 866 + 512},
    "block-edge-into-face": {"lower": 866 + 512, "upper": 218 + 48},
    "box-corner-into-sphere": {"sphere": 452 + 192, "box": 218 + 38},
    "cylinder-across-edge": {"block": 866 + 512, "cylinder": 646 + 160},
    "mesh-into-block": {"block": 866 + 512, "nut": 523 + 112},
}

#: scenarios that take more than ~5 s each (build, run, write, check) on 2 cores; none does
#: today (the paper's scenes, the largest, take ~2.5 s)
SLOW: set[str] = set()

#: the paper's own scenes: they name their radial detector for mode "paper" only
PAPER_SCENES = {"paper", "paper-rigid-sphere"}


def _params(names):
    out = []
    for n in names:
        marks = [pytest.mark.slow] if n in SLOW else []
        out.append(pytest.param(n, marks=marks))
    return out


# --- what every built-in is -------------------------------------------------------------------


def test_every_builtin_has_expected_counts_here():
    assert set(builtin_scenarios()) == set(EXPECTED)


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_counts(name):
    scenario = load_scenario(name)
    net = scenario.network()
    expected = EXPECTED[name]
    assert net.names == tuple(expected)
    assert net.n_objects == len(expected)
    assert np.bincount(net.object_index).tolist() == list(expected.values())
    assert net.n_nodes == sum(expected.values())
    surface = np.bincount(net.object_index[net.topology.surface], minlength=net.n_objects)
    assert (surface < np.bincount(net.object_index)).all()  # every object has interior points
    assert 0 < int((net.status == 0).sum()) < net.n_nodes


@pytest.mark.parametrize("name", sorted(set(EXPECTED) - PAPER_SCENES))
def test_new_builtins_use_the_default_mode_and_tolerances(name):
    scenario = load_scenario(name)
    for key in ("mode", "options", "alpha", "gamma", "beta", "eps1", "eps2", "engine"):
        assert key not in scenario.solver, f"{name}: [solver] {key} set"
    assert scenario.detector_kind is None  # the mode's own detector
    assert scenario.detector() is None


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_documented(name):
    scenario = load_scenario(name)
    assert scenario.description
    assert scenario.source.startswith("#")  # a comment saying what it shows
    assert re.search(rf"^## `{re.escape(name)}`", DOCS.read_text(encoding="utf-8"), re.M), (
        f"docs/scenarios.md has no section for {name}"
    )


# --- run, write, read back, check -------------------------------------------------------------


@pytest.fixture(scope="module", params=_params(sorted(EXPECTED)))
def finished(request, tmp_path_factory):
    """Each built-in run once in the default mode (vectorised engine), its results written."""
    name = request.param
    scenario = load_scenario(name)
    start = time.perf_counter()
    network = scenario.network()
    setup = time.perf_counter() - start
    start = time.perf_counter()
    result = scenario.run(network=network, engine="vectorized")
    wall = time.perf_counter() - start
    out = write_results(result, scenario, tmp_path_factory.mktemp(name) / "results", wall,
                        setup_time_s=setup, figures=False)  # fmt: skip
    return name, scenario, result, out


def test_converges_in_the_default_mode(finished):
    name, scenario, result, out = finished
    report = read_results(out).report
    assert report["mode"] == "converging"
    assert report["engine"] == "vectorized"
    assert report["status"] == "converged", (
        f"{name}: {report['status']} after {report['rounds']} rounds, max penetration "
        f"{report['max_penetration']} (eps1 {report['eps1']}), max force "
        f"{report['max_residual_force']} (eps2 {report['eps2']})"
    )
    assert report["converged"] is True
    # run()'s default tolerances: 1 % of the mean surface edge, 1e-3 min k of it on force
    length = result.network.mean_edge_length()
    assert report["eps1"] == pytest.approx(0.01 * length, rel=1e-12)
    assert report["eps2"] == pytest.approx(1e-3 * float(np.min(result.network.k)) * length,
                                           rel=1e-12)  # fmt: skip
    assert report["max_penetration"] < report["eps1"]
    assert report["max_residual_force"] < report["eps2"]
    assert report["nodes"] == sum(EXPECTED[name].values())
    assert [o["nodes"] for o in report["objects"]] == list(EXPECTED[name].values())


def test_written_state_passes_the_checker(finished):
    name, scenario, result, out = finished
    state = load_state(out)
    results = read_results(out)
    np.testing.assert_array_equal(results.positions, state["positions"])
    np.testing.assert_array_equal(results.rest_positions, state["rest_positions"])
    if result.settings.get("options", {}).get("contact") == "force":
        # the converging mode's contact forces must be on disk, or the checker sees none
        missing = [k for k in ("contact_vertices", "contact_forces") if k not in state]
        assert not missing, (
            f"{name}: state.npz has no {' / '.join(missing)} (results.state_arrays takes them "
            "from network.correspondences(), which carries no triangles)"
        )
    report = check_all(state)
    assert report.ok, f"{name}:\n{report}"
    for check in ("fixed_nodes_unmoved", "free_nodes_balanced", "no_vertex_inside"):
        assert report[check].applicable, f"{name}: {check} had nothing to check"
    assert report["action_equals_reaction"].ok
    print(f"\n{name}: {_figures(results.report, report)}")


def _figures(written: dict, report) -> str:
    """The row of docs/scenarios.md's table."""
    aer = report["action_equals_reaction"]
    aer_text = f"{100 * aer.value:.2g} %" if aer.applicable and aer.value is not None else "n/a"
    deepest = report["no_vertex_inside"].value
    crossings = report["surface_crossings"]
    volume = crossings.details.get("volume")
    volume_text = "-" if volume is None else f"{volume / report.length**3:.3g} L^3"
    return (
        f"{written['rounds']} rounds, {written['wall_time_s']:.2f} s; "
        f"penetration / eps1 = {written['max_penetration'] / written['eps1']:.2f}; "
        f"force / eps2 = {written['max_residual_force'] / written['eps2']:.2f}; "
        f"action vs reaction {aer_text}; "
        f"deepest vertex {deepest / report.length:.2g} L; "
        f"crossings {crossings.value}, volume {volume_text}"
    )


# --- the literal formalism, honestly ----------------------------------------------------------


def test_paper_mode_runs_and_says_it_did_not_converge(tmp_path):
    scenario = load_scenario("two-spheres")
    start = time.perf_counter()
    result = scenario.run(mode="paper", max_rounds=40)
    wall = time.perf_counter() - start
    assert not result.converged
    assert result.status in ("max_rounds", "diverged")
    out = write_results(result, scenario, tmp_path / "paper-mode", wall, figures=False)
    report = read_results(out).report
    assert report["mode"] == "paper"
    assert report["converged"] is False
    assert report["status"] == result.status
    # what it says is what is there: not balanced, or not separated, or both
    force, depth = report["max_residual_force"], report["max_penetration"]
    assert force is None or depth is None or force >= report["eps2"] or depth >= report["eps1"]
    assert np.isfinite(load_state(out)["positions"]).all()  # never NaN in the output


# --- a finding, kept as a test ------------------------------------------------------------------


def test_two_spheres_deeper_converges():
    """docs/scenarios.md 'Findings': at 14 units of overlap (2.6 L) two-spheres cycled with the
    triangle's normal as the contact direction (a rim vertex hopped between two neighbouring
    facets); with the smoothed normals of issue 10 it converges, and passes the checker."""
    text = load_scenario("two-spheres").source
    for old, new in (
        ("[-25.0, 0.0, 0.0]", "[-23.0, 0.0, 0.0]"),
        ("x <= -25.0", "x <= -23.0"),
        ("[15.0, 0.0, 0.0]", "[13.0, 0.0, 0.0]"),
        ("x >= 14.5", "x >= 13.0"),  # the scene of the finding (docs/scenarios.md)
    ):
        assert old in text
        text = text.replace(old, new)
    result = parse_scenario(text).run(max_rounds=300)
    assert result.converged
    report = check_all(result)
    assert report.ok, str(report)
    assert report["surface_crossings"].value == 0
