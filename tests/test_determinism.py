"""Determinism: the same scenario gives the same bits, run after run and process after process;
the two engines give the same final state to rounding."""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import dynnet
from dynnet import DynamicNetwork
from dynnet.cli import main
from dynnet.files.checkpoint import differing_arrays
from dynnet.files.results import read_results, state_arrays
from dynnet.scenarios import load_scenario
from dynnet.testing import scenes

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory):
    """``dynnet run paper`` in this process (vectorised engine, no figures)."""
    out = tmp_path_factory.mktemp("paper") / "out"
    stdout, stderr = io.StringIO(), io.StringIO()
    code = main(["run", "paper", "--out", str(out), "--no-figures", "--quiet",
                 "--engine", "vectorized"], stdout=stdout, stderr=stderr)  # fmt: skip
    assert code == 0, stderr.getvalue()
    return read_results(out)


def test_the_same_scenario_twice_in_one_process_gives_the_same_bits(paper_run):
    """The paper's scenario run again in this process: every array of state.npz equal, bit for
    bit (the network, the spectrum's step, the detector's lists are rebuilt from scratch)."""
    scenario = load_scenario("paper")
    again = state_arrays(scenario.run(engine="vectorized"))
    assert paper_run.report["status"] == "converged"
    assert differing_arrays(again, paper_run.arrays) == []


def test_another_process_with_another_hash_seed_gives_the_same_bits(paper_run, tmp_path):
    """``python -m dynnet run paper`` in a new process whose ``PYTHONHASHSEED`` differs from
    this one's (set iteration order and hashing change): the same state.npz bits and the same
    report.json except the timings."""
    seed = "1" if os.environ.get("PYTHONHASHSEED") != "1" else "2"
    env = {**os.environ, "PYTHONPATH": str(ROOT), "PYTHONHASHSEED": seed}
    out = tmp_path / "out"
    subprocess.run([sys.executable, "-m", "dynnet", "run", "paper", "--out", str(out),
                    "--no-figures", "--quiet", "--engine", "vectorized"],
                   env=env, check=True, timeout=300)  # fmt: skip
    other = read_results(out)
    assert differing_arrays(other.arrays, paper_run.arrays) == []
    timings = ("wall_time_s", "setup_time_s", "certificate_time_s")
    strip = lambda report: {k: v for k, v in report.items() if k not in timings}  # noqa: E731
    assert json.dumps(strip(other.report)) == json.dumps(strip(paper_run.report))


def test_the_engines_reach_the_same_final_state():
    """Two boxes pressed together (grids offset), run to convergence with the default settings
    (the step from the spectrum, surface contact with forces, momentum): the object and the
    vectorised engine stop after the same rounds with every state.npz array equal to 1e-9
    relative (integers exactly). tests/test_engine_equivalence.py compares single rounds."""
    results = [dynnet.run(DynamicNetwork.from_meshes(scenes.two_boxes(divisions=2)),
                          engine=engine, max_rounds=200)
               for engine in ("object", "vectorized")]  # fmt: skip
    assert [r.status for r in results] == ["converged", "converged"]
    assert results[0].rounds == results[1].rounds and results[0].settings == results[1].settings
    a, b = (state_arrays(r) for r in results)
    assert sorted(a) == sorted(b)
    for name in a:
        if a[name].dtype.kind == "f":
            scale = max(float(np.nanmax(np.abs(a[name]), initial=0.0)), 1e-300)
            np.testing.assert_allclose(a[name], b[name], rtol=0, atol=1e-9 * scale,
                                       equal_nan=True, err_msg=name)  # fmt: skip
        else:
            np.testing.assert_array_equal(a[name], b[name], err_msg=name)


def test_the_direct_engine_is_deterministic():
    """``engine="direct"`` (a sparse factorisation with an active set) twice: the same bits."""
    runs = [state_arrays(dynnet.run(DynamicNetwork.from_meshes(scenes.sphere_into_box()),
                                    engine="direct"))
            for _ in range(2)]  # fmt: skip
    assert differing_arrays(*runs) == []
