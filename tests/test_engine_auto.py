"""``engine="auto"``: which engine runs, and why (dynnet.solve.direct.choose_engine, dynnet.run, the
command's default)."""

import io
import json

import numpy as np
import pytest

import dynnet
import dynnet.solve.direct
from dynnet import DynamicNetwork, Material
from dynnet.cli import main
from dynnet.collision.detectors import NearestVertexDetector
from dynnet.collision.surface.detector import SurfacePointDetector
from dynnet.files.trace import Trace
from dynnet.meshes import Body, paper_scene, subdivided_box
from dynnet.solve.direct import (
    AUTO_DIRECT_MAX_NODES,
    AUTO_DIRECT_NODES,
    choose_engine,
    loose_nodes,
)

SCENARIO = """
name = "boxes"

[[objects]]
name = "lower"
mesh = { primitive = "box", edge = 1.0, divisions = 4 }
material = { k = 1.0 }
fixed = "z <= -0.4"

[[objects]]
name = "upper"
mesh = { primitive = "box", edge = 0.7, divisions = 4 }
translation = [0.03, 0.02, 0.8]
material = { k = 2.0 }
fixed = "z >= 0.75"
"""


def two_boxes(floating: bool = False):
    """The boxes of ``SCENARIO`` (the upper one held, unless ``floating``)."""
    return DynamicNetwork.from_meshes([
        Body("lower", subdivided_box(1.0, 4), Material(1.0), fixed="z <= -0.4"),
        Body("upper", subdivided_box(0.7, 4), Material(2.0),
             fixed="z >= 9" if floating else "z >= 0.75", translation=(0.03, 0.02, 0.8)),
    ])  # fmt: skip


@pytest.fixture()
def small_threshold(monkeypatch):
    """The size rule moved below the test scenes, so that they take the direct solver."""
    monkeypatch.setattr(dynnet.solve.direct, "AUTO_DIRECT_NODES", 10)


def test_the_paper_scene_is_solved_directly():
    net = DynamicNetwork.from_meshes(paper_scene())
    assert net.n_nodes >= AUTO_DIRECT_NODES
    choice = choose_engine(net)
    assert choice.engine == "direct" and f"{net.n_nodes} nodes" in choice.reason
    assert choose_engine(net, SurfacePointDetector()).engine == "direct"


def test_small_networks_run_rounds():
    net = two_boxes()
    assert net.n_nodes < AUTO_DIRECT_NODES
    choice = choose_engine(net)
    assert choice.engine == "vectorized"
    assert choice.reason == f"{net.n_nodes} nodes < {AUTO_DIRECT_NODES}"


def test_networks_past_the_direct_solvers_memory_run_rounds(monkeypatch):
    """Past AUTO_DIRECT_MAX_NODES the direct solver's dense blocks would not fit: rounds."""
    net = DynamicNetwork.from_meshes(paper_scene())
    assert AUTO_DIRECT_NODES <= net.n_nodes <= AUTO_DIRECT_MAX_NODES
    monkeypatch.setattr(dynnet.solve.direct, "AUTO_DIRECT_MAX_NODES", net.n_nodes - 1)
    choice = choose_engine(net)
    assert choice.engine == "vectorized"
    assert choice.reason.startswith(f"{net.n_nodes} nodes > {net.n_nodes - 1}")


@pytest.mark.usefixtures("small_threshold")
@pytest.mark.parametrize(
    "kwargs, reason",
    [
        ({"mode": "paper"}, "mode 'paper' runs rounds"),
        ({"options": {"contact": "transmitted"}}, "contact 'transmitted' runs rounds"),
        ({"detector": NearestVertexDetector()}, "the detector gives no surface points"),
        ({"detector": lambda x: {}}, "the detector gives no surface points"),
        ({"rounds_for": "a trace"}, "a trace needs rounds"),
    ],
)
def test_what_only_rounds_can_do_runs_rounds(kwargs, reason):
    net = two_boxes()
    assert choose_engine(net).engine == "direct"
    detector = kwargs.pop("detector", None)
    choice = choose_engine(net, detector, **kwargs)
    assert (choice.engine, choice.reason) == ("vectorized", reason)


@pytest.mark.usefixtures("small_threshold")
def test_an_object_held_by_nothing_runs_rounds():
    net = two_boxes(floating=True)
    loose = loose_nodes(net)
    assert loose.any() and (net.object_index[loose] == 1).all() and (net.status[loose] == 1).all()
    assert not loose_nodes(two_boxes()).any()
    choice = choose_engine(net)
    assert (choice.engine, choice.reason) == ("vectorized", "object 'upper' is not held by a "
                                              "fixed node")  # fmt: skip


@pytest.mark.usefixtures("small_threshold")
def test_run_auto_says_which_engine_ran_and_why():
    net = two_boxes()
    result = dynnet.run(net, engine="auto")
    assert result.engine == "direct" and result.settings["engine"] == "direct"
    assert result.settings["engine_choice"] == {
        "asked": "auto", "engine": "direct", "reason": choose_engine(net).reason,
    }  # fmt: skip
    x_auto = net.positions()
    dynnet.solve.direct.solve_equilibrium(net)
    np.testing.assert_array_equal(net.positions(), x_auto)  # the same solver, nothing else
    traced = dynnet.run(net, engine="auto", trace=Trace([0], 1), max_rounds=3)
    assert traced.engine == "vectorized" and traced.rounds == 3 and traced.trace is not None
    assert traced.settings["engine_choice"]["reason"] == "a trace needs rounds"
    stepped = dynnet.run(net, engine="auto", alpha=0.01, max_rounds=2)
    assert stepped.engine == "vectorized" and stepped.rounds == 2
    assert stepped.settings["engine_choice"]["reason"] == "a step size (alpha) needs rounds"


def call(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    code = main(list(argv), stdout=out, stderr=err)
    return code, out.getvalue(), err.getvalue()


@pytest.fixture()
def scenario_file(tmp_path):
    file = tmp_path / "boxes.toml"
    file.write_text(SCENARIO)
    return file


def report(directory) -> dict:
    return json.loads((directory / "report.json").read_text())


def test_the_command_runs_auto_by_default(scenario_file, tmp_path):
    code, out, err = call("run", str(scenario_file), "--out", str(tmp_path / "r"), "--no-figures")
    assert code == 0, err
    written = report(tmp_path / "r")
    assert written["engine"] == "vectorized" and (tmp_path / "r" / "trace.npz").exists()
    reason = written["settings"]["engine_choice"]["reason"]
    assert reason.endswith(f"nodes < {AUTO_DIRECT_NODES}")
    assert out.splitlines()[0].startswith(f"{written['status']}: {written['rounds']} rounds "
                                          f"(vectorized, auto: {reason}) in ")  # fmt: skip


@pytest.mark.usefixtures("small_threshold")
def test_the_command_picks_direct_unless_rounds_are_needed(scenario_file, tmp_path):
    code, out, err = call("run", str(scenario_file), "--out", str(tmp_path / "d"), "--no-figures")
    assert code == 0, err
    written = report(tmp_path / "d")
    assert written["engine"] == "direct" and not (tmp_path / "d" / "trace.npz").exists()
    assert written["settings"]["engine_choice"]["engine"] == "direct"
    assert f"{written['rounds']} outer iterations (direct, auto: " in out.splitlines()[0]
    # "--trace none" asks for no trace: still direct
    code, _, err = call("run", str(scenario_file), "--out", str(tmp_path / "n"), "--no-figures",
                        "--trace", "none")  # fmt: skip
    assert code == 0, err
    assert report(tmp_path / "n")["engine"] == "direct"
    for flags, why in [
        (["--checkpoint-every", "5"], "--checkpoint-every"),
        (["--trace", "0,1"], "--trace"),
        (["--trace-every", "2"], "--trace-every"),
        (["--alpha", "0.01"], "--alpha"),
    ]:
        folder = tmp_path / why.strip("-")
        code, out, err = call("run", str(scenario_file), "--out", str(folder), "--no-figures",
                              "--max-rounds", "3", *flags)  # fmt: skip
        assert code == 0, err
        written = report(folder)
        assert written["engine"] == "vectorized" and written["rounds"] == 3, flags
        assert written["settings"]["engine_choice"]["reason"] == f"{why} needs rounds"
        assert f"(vectorized, auto: {why} needs rounds)" in out
    # an explicit engine is not second-guessed, and records no choice
    code, _, err = call("run", str(scenario_file), "--out", str(tmp_path / "o"), "--no-figures",
                        "--engine", "object", "--max-rounds", "1")  # fmt: skip
    assert code == 0, err
    written = report(tmp_path / "o")
    assert written["engine"] == "object" and "engine_choice" not in written["settings"]


@pytest.mark.usefixtures("small_threshold")
def test_a_direct_run_has_no_rounds_to_explain(scenario_file, tmp_path):
    code, _, err = call("run", str(scenario_file), "--out", str(tmp_path / "d"), "--no-figures")
    assert code == 0, err
    code, _, err = call("inspect", str(tmp_path / "d"), "--node", "0", "--round", "1")
    assert code == 2
    assert "direct solver (--engine auto chose it) has no rounds to replay" in err
    assert "--engine vectorized" in err


def test_auto_runs_the_rounds_when_the_direct_solver_does_not_converge(
    monkeypatch, scenario_file, tmp_path
):
    """Where the direct solver ends without a certified result (it may cycle between contact
    sets), auto runs the rounds after it and says so, in the library and on the command line."""
    solve = dynnet.solve.direct.solve_equilibrium

    def stalling(*args, **kwargs):
        kwargs["max_iterations"] = 1  # one outer iteration cannot settle these boxes
        return solve(*args, **kwargs)

    monkeypatch.setattr(dynnet.solve.direct, "solve_equilibrium", stalling)
    monkeypatch.setattr(dynnet.solve.direct, "AUTO_DIRECT_NODES", 10)
    result = dynnet.run(two_boxes(), engine="auto")
    assert result.engine == "vectorized" and result.converged
    reason = result.settings["engine_choice"]["reason"]
    assert (
        "the direct solver ended max_rounds after 1 outer iterations, so the rounds ran" in reason
    )
    code, out, _ = call("run", str(scenario_file), "--out", str(tmp_path / "o"), "--no-figures")
    report = json.loads((tmp_path / "o" / "report.json").read_text())
    assert code == 0 and report["engine"] == "vectorized" and "so the rounds ran" in out
    assert report["settings"]["engine_choice"]["engine"] == "vectorized"
