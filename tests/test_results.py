"""Results on disk: exact round trips, the report's keys, atomic writes."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import dynnet
from dynnet.errors import InputError
from dynnet.files.results import read_results, results_from_run, state_arrays, write_results
from dynnet.scenarios import parse_scenario

SCENARIO = """
name = "tiny"
edge_rule = "faces"

[solver]
alpha = 0.05
max_rounds = 2
engine = "object"

[[objects]]
name = "lower"
mesh = { primitive = "box", edge = 2.0, divisions = 2 }
material = { k = 1.0 }
fixed = "z <= -0.5"

[[objects]]
name = "upper"
mesh = { primitive = "box", edge = 2.0, divisions = 2 }
translation = [0.3, 0.2, 1.7]
material = { k = 2.0, h = 0.1 }
fixed = "z >= 2.5"
force = [0.0, 0.0, -0.01]
"""

REPORT_KEYS = {
    "converged", "status", "rounds", "max_penetration", "max_residual_force", "eps1", "eps2",
    "engine", "mode", "options", "wall_time_s", "nodes", "internal_edges",
    "external_edges_conceptual", "active_external_edges", "scenario",
}  # fmt: skip
STATE_KEYS = {
    "rest_positions", "positions", "status", "object_index", "k", "h", "internal_edges",
    "correspondences", "correspondence_weights", "internal_weights", "chi3", "external_input",
    "faces", "face_object", "history_max_penetration", "history_max_force",
    "history_penetrating", "history_alpha",
}  # fmt: skip


@pytest.fixture(scope="module")
def scenario():
    return parse_scenario(SCENARIO)


@pytest.fixture(scope="module")
def result(scenario):
    return scenario.run()


def test_write_then_read_round_trips_every_array(result, scenario, tmp_path):
    out = write_results(result, scenario, tmp_path / "out", 1.25, figures=False)
    saved = read_results(out)
    expected = state_arrays(result)
    assert STATE_KEYS <= set(saved.arrays)
    assert set(saved.arrays) == set(expected)
    for name, array in expected.items():
        assert saved[name].dtype == array.dtype, name
        assert saved[name].shape == array.shape, name
        assert np.array_equal(saved[name], array, equal_nan=array.dtype.kind == "f"), name
    for name, values in result.history_arrays().items():
        assert np.array_equal(saved.history[name], values, equal_nan=True)
    net = result.network
    n, m = net.n_nodes, len(net.internal_edges)
    assert saved["positions"].shape == (n, 3) and saved["internal_edges"].shape == (m, 2)
    assert np.array_equal(saved["positions"], net.positions())
    assert np.array_equal(saved["correspondences"], net.correspondences().pairs())
    assert saved["correspondence_weights"].shape == (len(saved["correspondences"]),)
    assert np.array_equal(saved["internal_weights"], net.internal_weights())
    assert saved.names == ("lower", "upper")


def test_meshes_are_the_deformed_surfaces(result, scenario, tmp_path):
    saved = read_results(write_results(result, scenario, tmp_path / "out", 1.0, figures=False))
    positions = result.network.positions()
    for b, name in enumerate(("lower", "upper")):
        mesh = saved.meshes[name]
        ids = np.flatnonzero(result.network.object_index == b)
        # PLY stores single precision; state.npz has the exact float64 values
        assert np.array_equal(np.asarray(mesh.vertices), positions[ids].astype(np.float32))
        assert np.array_equal(mesh.faces + ids[0], result.network.faces[saved["face_object"] == b])


def test_report_keys_and_values(result, scenario, tmp_path):
    out = write_results(result, scenario, tmp_path / "out", 2.5, setup_time_s=0.5, figures=False)
    report = json.loads((out / "report.json").read_text())
    assert REPORT_KEYS <= set(report)
    net = result.network
    assert report["converged"] is result.converged and report["status"] == result.status
    assert report["rounds"] == result.rounds == 2
    assert report["nodes"] == net.n_nodes == 52
    assert report["internal_edges"] == len(net.internal_edges)
    assert report["external_edges_conceptual"] == 2 * 26 * 26
    assert report["active_external_edges"] == net.active_external_edges
    assert report["engine"] == "object" and report["wall_time_s"] == 2.5
    assert report["setup_time_s"] == 0.5
    assert report["mode"] == result.settings.get("mode", "paper")
    assert report["options"] == result.settings.get("options", {})
    assert report["scenario"]["text"] == SCENARIO
    assert report["scenario"]["parsed"] == scenario.as_dict()
    assert report["eps1"] == result.eps1 and report["max_penetration"] == result.max_penetration
    assert [o["mesh"] for o in report["objects"]] == ["lower.ply", "upper.ply"]
    assert report["format"] == "dynnet-results" and report["format_version"] == 1


def test_non_finite_numbers_are_null(scenario, tmp_path):
    result = scenario.run()
    result.history[-1].max_penetration = math.nan
    result.history[-1].max_force = math.inf
    out = write_results(result, scenario, tmp_path / "out", 1.0, figures=False)
    report = json.loads((out / "report.json").read_text())  # strict JSON: no NaN
    assert report["max_penetration"] is None and report["max_residual_force"] is None


def test_failure_midway_leaves_nothing_behind(result, scenario, tmp_path, monkeypatch):
    def broken(*args, **kwargs):
        raise RuntimeError("figure writer broke")

    monkeypatch.setattr("dynnet.drawing.write_figures", broken)
    with pytest.raises(RuntimeError, match="figure writer broke"):
        write_results(result, scenario, tmp_path / "out", 1.0)
    assert list(tmp_path.iterdir()) == []


def test_failure_leaves_an_existing_directory_untouched(result, scenario, tmp_path, monkeypatch):
    out = write_results(result, scenario, tmp_path / "out", 1.0, figures=False)
    (out / "mine.txt").write_text("keep me")
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    def broken(*args, **kwargs):
        raise RuntimeError("figure writer broke")

    monkeypatch.setattr("dynnet.drawing.write_figures", broken)
    with pytest.raises(RuntimeError):
        write_results(result, scenario, out, 9.0)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


def test_existing_results_are_replaced_whole(result, scenario, tmp_path):
    out = write_results(result, scenario, tmp_path / "out", 1.0, figures=False)
    (out / "stale.txt").write_text("from an older run")
    write_results(result, scenario, out, 3.0, figures=False)
    assert not (out / "stale.txt").exists()
    assert json.loads((out / "report.json").read_text())["wall_time_s"] == 3.0
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


def test_refuses_to_replace_other_directories(result, scenario, tmp_path):
    other = tmp_path / "documents"
    other.mkdir()
    (other / "thesis.tex").write_text("precious")
    with pytest.raises(InputError, match="refusing to replace"):
        write_results(result, scenario, other, 1.0, figures=False)
    assert (other / "thesis.tex").read_text() == "precious"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["documents"]
    empty = tmp_path / "empty"
    empty.mkdir()
    write_results(result, scenario, empty, 1.0, figures=False)
    assert (empty / "report.json").is_file()


def test_no_pickles(result, scenario, tmp_path):
    out = write_results(result, scenario, tmp_path / "out", 1.0, figures=False)
    with np.load(out / "state.npz", allow_pickle=False) as data:
        assert all(data[name].dtype != object for name in data.files)


def test_read_results_of_a_non_results_directory(tmp_path):
    with pytest.raises(InputError, match="report.json"):
        read_results(tmp_path)


def test_in_memory_results_match(result):
    in_memory = results_from_run(result)
    assert in_memory.report["nodes"] == result.network.n_nodes
    assert np.array_equal(in_memory.positions, result.network.positions())
    assert isinstance(dynnet.__version__, str)
