"""The dynnet command: a small scenario end to end, and one clear line for bad input."""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dynnet.cli import main
from dynnet.drawing import DPI, FIGURE_FILES, FIGURE_SIZE
from dynnet.scenarios import builtin_scenarios, solver_keys

ROOT = Path(__file__).resolve().parents[1]

SCENARIO = """
name = "two-boxes"
description = "two small boxes pressed together"
edge_rule = "faces"

[solver]
max_rounds = 3

[[objects]]
name = "lower"
mesh = { primitive = "box", edge = 2.0, divisions = 2 }
material = { k = 1.0 }
fixed = "z <= -0.5"

[[objects]]
name = "upper"
mesh = { primitive = "box", edge = 2.0, divisions = 3 }
translation = [0.3, 0.2, 1.7]
material = { k = 2.0 }
fixed = "z >= 2.5"
"""


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def call(*argv: str, stderr=None) -> tuple[int, str, str]:
    out, err = io.StringIO(), stderr if stderr is not None else io.StringIO()
    code = main(list(argv), stdout=out, stderr=err)
    return code, out.getvalue(), err.getvalue()


@pytest.fixture()
def scenario_file(tmp_path) -> Path:
    file = tmp_path / "boxes.toml"
    file.write_text(SCENARIO)
    return file


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """One end-to-end run (figures included), shared by the checks below."""
    pytest.importorskip("matplotlib")
    folder = tmp_path_factory.mktemp("run")
    (folder / "boxes.toml").write_text(SCENARIO)
    stderr = Terminal()
    with pytest.MonkeyPatch.context() as env:
        env.delenv("CI", raising=False)  # a terminal outside CI: progress shown (dynnet.progress)
        code, out, err = call("run", str(folder / "boxes.toml"), "--out", str(folder / "out"),
                              "--max-rounds", "2", stderr=stderr)  # fmt: skip
    return code, out, err, folder / "out"


def test_run_end_to_end(finished):
    code, out, err, directory = finished
    assert code == 0, err
    names = {p.name for p in directory.iterdir()}
    expected = {"report.json", "state.npz", "trace.npz", "lower.ply", "upper.ply", *FIGURE_FILES}
    assert expected == names
    report = json.loads((directory / "report.json").read_text())
    assert report["rounds"] == 2 and report["scenario"]["text"] == SCENARIO
    assert report["engine"] == ("vectorized" if "vectorized" in _engines() else "object")
    # two lines on stdout: status, rounds, wall time, penetration, force, directory; then the
    # certificate's verdict
    summary, verdict = out.splitlines()
    assert report["status"] in summary and "2 rounds" in summary and str(directory) in summary
    assert verdict.startswith("certified" if report["certificate"]["passed"] else "not certified")
    assert "max penetration" in out and "max residual force" in out


def test_progress_on_a_terminal(finished):
    _, _, err, _ = finished
    assert "round" in err and "max penetration" in err and "\r" in err


def test_figures_are_pictures_of_the_expected_size(finished):
    from matplotlib.image import imread

    directory = finished[3]
    width, height = round(FIGURE_SIZE[0] * DPI), round(FIGURE_SIZE[1] * DPI)
    for name in FIGURE_FILES:
        image = imread(directory / name)
        assert image.shape[:2] == (height, width), name
        assert float(np.var(image[..., :3])) > 0, f"{name} is blank"


def test_quiet_run_prints_nothing_and_no_progress_off_a_terminal(scenario_file, tmp_path):
    code, out, err = call("run", str(scenario_file), "--out", str(tmp_path / "q"), "--quiet",
                          "--max-rounds", "1", "--no-figures", "--engine", "object")  # fmt: skip
    assert (code, out, err) == (0, "", "")
    report = json.loads((tmp_path / "q" / "report.json").read_text())
    assert report["engine"] == "object" and report["rounds"] == 1
    code, out, err = call("run", str(scenario_file), "--out", str(tmp_path / "p"),
                          "--max-rounds", "0", "--no-figures", "--alpha", "0.01")  # fmt: skip
    assert code == 0 and err == "" and out.count("\n") == 2


def test_direct_engine_solves_from_the_command_and_refuses_checkpoints(scenario_file, tmp_path):
    """``--engine direct`` writes results like the rounds do (no trace: it runs no rounds); it
    has nothing to checkpoint, so --checkpoint-every is refused before any work."""
    code, out, err = call("run", str(scenario_file), "--out", str(tmp_path / "d"), "--quiet",
                          "--no-figures", "--engine", "direct", "--max-rounds", "50")  # fmt: skip
    assert (code, err) == (0, "")
    report = json.loads((tmp_path / "d" / "report.json").read_text())
    assert report["engine"] == "direct" and report["status"] == "converged"
    assert not (tmp_path / "d" / "trace.npz").exists()
    code, _, err = call("run", str(scenario_file), "--out", str(tmp_path / "e"), "--engine",
                        "direct", "--checkpoint-every", "5")  # fmt: skip
    assert code == 2 and "nothing to checkpoint" in err and not (tmp_path / "e").exists()


def test_scenario_list_and_show():
    code, out, _ = call("scenario", "list")
    assert code == 0
    assert [line.split()[0] for line in out.splitlines()] == list(builtin_scenarios())
    code, out, _ = call("scenario", "show", "paper")
    assert code == 0 and 'name = "paper"' in out and "[[objects]]" in out


def _engines():
    from dynnet.solve.scheduler import _engine_classes

    return _engine_classes()


def one_error_line(err: str) -> str:
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("dynnet: error: ") and "Traceback" not in err
    return lines[0]


@pytest.mark.parametrize(
    "argv, expected",
    [
        (["run", "papr", "--out", "{tmp}/o"], "did you mean 'paper'"),
        (["run", "{tmp}/missing.toml", "--out", "{tmp}/o"], "not found"),
        (["run", "{tmp}/broken.toml", "--out", "{tmp}/o"], "TOML syntax error"),
        (["run", "{tmp}/unknown.toml", "--out", "{tmp}/o"], "did you mean 'max_rounds'"),
        (["run", "{tmp}/boxes.toml", "--out", "{tmp}/o", "--max-rounds", "x"], "--max-rounds"),
        (["run", "{tmp}/boxes.toml", "--out", "{tmp}/o", "--max-rounds", "-1"], "--max-rounds"),
        (["run", "{tmp}/boxes.toml", "--out", "{tmp}/o", "--alpha", "-1"], "--alpha"),
        (["run", "{tmp}/boxes.toml", "--out", "{tmp}/o", "--engine", "gpu"], "--engine"),
        (["run", "{tmp}/boxes.toml", "--out", "{tmp}/o", "--mode", "sideways"], "--mode"),
        (["run", "{tmp}/boxes.toml"], "--out"),
        (["run", "{tmp}/boxes.toml", "--out", "{tmp}"], "refusing to replace"),
        (["scenario", "show", "nope"], "no such built-in scenario"),
        (["scenario"], "ACTION"),
        (["fly"], "invalid choice"),
    ],
)
def test_bad_input_exits_2_with_one_line(argv, expected, scenario_file, tmp_path):
    tmp = str(tmp_path)
    (tmp_path / "broken.toml").write_text("[solver\nalpha = 1")
    (tmp_path / "unknown.toml").write_text(SCENARIO.replace("max_rounds", "max_round"))
    (tmp_path / "documents.txt").write_text("not a results directory")
    code, out, err = call(*[a.replace("{tmp}", tmp) for a in argv])
    assert code == 2 and out == ""
    assert expected in one_error_line(err)
    assert not (tmp_path / "o").exists()


def test_mode_is_passed_through_or_refused(scenario_file, tmp_path):
    if "mode" in solver_keys():
        code, _, err = call("run", str(scenario_file), "--out", str(tmp_path / "m"),
                            "--mode", "paper", "--max-rounds", "1", "--no-figures")  # fmt: skip
        assert code == 0, err
        assert json.loads((tmp_path / "m" / "report.json").read_text())["mode"] == "paper"
    else:
        code, _, err = call("run", str(scenario_file), "--out", str(tmp_path / "m"),
                            "--mode", "converging")  # fmt: skip
        assert code == 2 and "no modes" in one_error_line(err)


def test_debug_shows_the_traceback(tmp_path):
    code, _, err = call("--debug", "run", "papr", "--out", str(tmp_path / "o"))
    assert (
        code == 2
        and "Traceback" in err
        and err.rstrip().splitlines()[-1].startswith("dynnet: error:")
    )
    code, _, err = call("run", "papr", "--out", str(tmp_path / "o"), "--debug")
    assert code == 2 and "Traceback" in err


def test_python_dash_m(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    done = subprocess.run([sys.executable, "-m", "dynnet", "scenario", "list"], cwd=tmp_path,
                          env=env, capture_output=True, text=True, timeout=120)  # fmt: skip
    assert done.returncode == 0 and "paper" in done.stdout
    done = subprocess.run([sys.executable, "-m", "dynnet", "run", "nope", "--out", "x"],
                          cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=120)  # fmt: skip
    assert done.returncode == 2 and done.stderr.count("\n") == 1
