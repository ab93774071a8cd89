"""Faults and interruption: atomic results, checkpoints, resuming bit for bit, exit statuses."""

from __future__ import annotations

import io
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dynnet import DynamicNetwork
from dynnet.cli import EXIT_INPUT, EXIT_NOT_CONVERGED, main
from dynnet.collision.surface.detector import SurfacePointDetector
from dynnet.errors import InputError
from dynnet.files import checkpoint
from dynnet.files.results import read_results, state_arrays, write_results
from dynnet.scenarios import parse_scenario
from dynnet.solve.scheduler import Scheduler, StabilityWarning
from dynnet.testing import scenes

ROOT = Path(__file__).resolve().parents[1]

#: Two boxes pressed together, 370 nodes, surfaces only: at the automatic step they converge in
#: about 60 rounds (about a second with the vectorised engine): time to interrupt it after its first
#: checkpoint. (Membranes this coarse are fragile: at a constant small step, alpha = 0.02 .. 0.08,
#: they crumple and stall or end uncertified, on main before the crease rows as well; the scene
#: used to be 154 nodes at alpha = 0.05, which converged in 208 rounds before them and stalls with
#: them.)
SCENARIO = """
name = "two-boxes"
edge_rule = "faces"

[solver]
engine = "vectorized"
options = { margin = 0.05 }

[[objects]]
name = "lower"
mesh = { primitive = "box", edge = 2.0, divisions = 5 }
material = { k = 1.0 }
fixed = "z <= -0.5"

[[objects]]
name = "upper"
mesh = { primitive = "box", edge = 2.0, divisions = 6 }
translation = [0.3, 0.2, 1.7]
material = { k = 2.0 }
fixed = "z >= 2.5"
"""


def call(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    code = main(list(argv), stdout=out, stderr=err)
    return code, out.getvalue(), err.getvalue()


def without_timings(report: dict) -> dict:
    timings = ("wall_time_s", "setup_time_s", "certificate_time_s")
    return {k: v for k, v in report.items() if k not in timings}


@pytest.fixture(scope="module")
def scenario_file(tmp_path_factory) -> Path:
    file = tmp_path_factory.mktemp("scenario") / "boxes.toml"
    file.write_text(SCENARIO)
    return file


@pytest.fixture(scope="module")
def uninterrupted(scenario_file, tmp_path_factory):
    """The run without interruption (in process, no periodic checkpoint)."""
    out = tmp_path_factory.mktemp("reference") / "out"
    code, _, err = call("run", str(scenario_file), "--out", str(out), "--no-figures", "--quiet",
                        "--checkpoint-every", "0")  # fmt: skip
    assert code == 0, err
    return read_results(out)


# --- the command, interrupted by a signal and resumed --------------------------------------------


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_leaves_a_checkpoint_and_resume_ends_bit_identical(
    signum, scenario_file, uninterrupted, tmp_path
):
    """Kill ``dynnet run`` after its first checkpoint: exit 128 + signal, a checkpoint of a
    completed round and no results; ``--resume`` ends with the uninterrupted run's state.npz,
    bit for bit, and its report.json except the timings."""
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    child = subprocess.Popen(
        [sys.executable, "-m", "dynnet", "run", str(scenario_file), "--out", str(out),
         "--no-figures", "--checkpoint-every", "2"],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    deadline = time.monotonic() + 60
    while not (out / checkpoint.CHECKPOINT).exists():
        assert child.poll() is None, child.communicate()
        assert time.monotonic() < deadline, "no checkpoint within 60 s"
        time.sleep(0.01)
    child.send_signal(signum)
    stdout, stderr = child.communicate(timeout=60)
    assert child.returncode == 128 + signum, stderr
    assert f"interrupted by {signal.Signals(signum).name} after round" in stderr
    assert "dynnet run --resume" in stderr and stdout == ""
    assert sorted(p.name for p in out.iterdir()) == [checkpoint.CHECKPOINT]  # no results
    assert [p.name for p in tmp_path.iterdir()] == ["out"]  # no temporary files
    saved = checkpoint.load(out)
    stopped = saved.rounds
    assert 2 <= stopped < uninterrupted.report["rounds"]
    assert saved.state["status"] is None and len(saved.state["arrays"]["history_round"]) == stopped

    code, summary, err = call("run", "--resume", str(out), "--no-figures")
    assert code == 0, err
    assert summary.startswith(f"converged: {uninterrupted.report['rounds']} rounds")
    resumed = read_results(out)
    assert checkpoint.differing_arrays(resumed.arrays, uninterrupted.arrays) == []
    assert without_timings(resumed.report) == without_timings(uninterrupted.report)
    assert not (out / checkpoint.CHECKPOINT).exists()  # replaced by the results


# --- in process: every rule of a checkpoint ------------------------------------------------------


def interrupt_at(round_: int):
    """A callback and a guard that behave as a signal arriving during round ``round_``."""

    class Guard:
        received = None

    guard = Guard()

    def callback(record):
        if record.round == round_:
            guard.received = signal.SIGINT

    return callback, guard


def run_interrupted_and_resumed(scenario, settings, stop: int, path: Path):
    """Run until round ``stop``, checkpoint, resume on a new network and scheduler."""
    callback, guard = interrupt_at(stop)
    network = scenario.network()
    identity = checkpoint.identity(scenario, settings, network)
    scheduler = checkpoint.scheduler_for(scenario, network, settings)
    with pytest.raises(checkpoint.Interrupted) as stopped:
        checkpoint.run_rounds(scheduler, path, identity, every=0, callback=callback, guard=guard)
    assert stopped.value.rounds == stop + 1 and stopped.value.exit_status == 130
    saved = checkpoint.load(path)
    network = scenario.network()
    identity = checkpoint.identity(scenario, settings, network)
    checkpoint.require_same_run(saved, identity)
    scheduler = checkpoint.scheduler_for(scenario, network, settings)
    result, _ = checkpoint.run_rounds(scheduler, path, identity, resume=saved, every=0)
    return result


@pytest.mark.parametrize(
    ("engine", "solver", "stop"),
    [("object", 'options = { step = "auto" }\nmax_rounds = 6', 2),
     ("vectorized", 'options = { step = "adaptive" }\nmax_rounds = 12', 7),
     ("vectorized", 'options = { step = "adaptive" }\nmax_rounds = 12', 0),
     ("vectorized", 'mode = "paper"\nmax_rounds = 12', 4)],
    ids=["object", "adaptive", "adaptive-from-round-0", "paper-mode"],
)  # fmt: skip
def test_resumed_rounds_equal_the_uninterrupted_ones(engine, solver, stop, tmp_path):
    """Both engines, the adaptive step rule (whose alpha is state) and the paper's mode (its
    contact model and detector): interrupted after round ``stop`` and resumed, the final state
    and every history record are the same bits."""
    text = SCENARIO.replace('engine = "vectorized"\noptions = { margin = 0.05 }',
                            f'engine = "{engine}"\n{solver}')  # fmt: skip
    text = text.replace("divisions = 5", "divisions = 2").replace("divisions = 6", "divisions = 4")
    # 26 + 98 nodes
    scenario = parse_scenario(text)
    settings = scenario.run_settings()
    reference = checkpoint.scheduler_for(scenario, scenario.network(), settings).run()
    resumed = run_interrupted_and_resumed(scenario, settings, stop, tmp_path / "c.npz")
    assert resumed.status == reference.status and resumed.rounds == reference.rounds
    assert resumed.history == reference.history
    assert resumed.settings == reference.settings  # AdaptiveStep's alpha included
    assert checkpoint.differing_arrays(state_arrays(resumed), state_arrays(reference)) == []


@settings(max_examples=8, deadline=None, derandomize=True)
@given(bodies=scenes.penetrating_scenes(), stop=st.integers(0, 30))
def test_any_scene_stopped_at_any_round_resumes_to_the_same_bits(bodies, stop):
    """Invariant: for random penetrating scenes (two or three objects, rigid or not, any k and
    h), a run saved to a checkpoint file after round ``stop`` and continued by a new scheduler on
    a new network ends with the same history and state.npz bits as the run never stopped."""
    reference = Scheduler(DynamicNetwork.from_meshes(bodies), engine="vectorized", max_rounds=60)
    expected = reference.run()
    first = Scheduler(DynamicNetwork.from_meshes(bodies), engine="vectorized", max_rounds=60)
    first.engine.live = False
    first.initialise()
    while first.rounds <= stop and first.step():
        pass
    with tempfile.TemporaryDirectory() as folder:
        path = checkpoint.save(Path(folder) / checkpoint.CHECKPOINT, first, {"scene": "drawn"})
        saved = checkpoint.load(path)
    second = Scheduler(DynamicNetwork.from_meshes(bodies), engine="vectorized", max_rounds=60)
    second.engine.live = False
    second.restore(saved.state)
    while second.status is None and second.step():
        pass
    second.finish()
    resumed = second.result()
    assert resumed.history == expected.history and resumed.status == expected.status
    assert checkpoint.differing_arrays(state_arrays(resumed), state_arrays(expected)) == []


class Forgetful:
    """A SurfacePointDetector that forgets its cache (neighbour lists, skin, inside statuses)
    before every call: what a resumed run's new detector does once."""

    wants_previous = True

    def __init__(self, detector: SurfacePointDetector):
        self.detector = detector

    def __call__(self, positions, topology, previous=None):
        self.detector._static = self.detector._epoch = None
        return self.detector(positions, topology, previous=previous)


@pytest.mark.parametrize("bodies", [scenes.sphere_into_box(), scenes.three_objects()],
                         ids=["sphere_into_box", "three_objects"])  # fmt: skip
def test_the_surface_detectors_cache_changes_no_bit(bodies):
    """Invariant: SurfacePointDetector's cache (Verlet lists with a skin, carried inside
    statuses) changes no result, so a checkpoint need not hold it: the rounds with the cache
    dropped before every detection equal the rounds with it, bit for bit."""
    runs = []
    for forget in (False, True):
        scheduler = Scheduler(DynamicNetwork.from_meshes(bodies), engine="vectorized")
        inner = scheduler.detector
        assert isinstance(inner, SurfacePointDetector)
        if forget:
            scheduler.detector = Forgetful(inner)
        result = scheduler.run()
        runs.append((result, state_arrays(result), inner.builds))
    (kept, kept_arrays, kept_builds), (dropped, dropped_arrays, dropped_builds) = runs
    assert kept.converged and kept.history == dropped.history
    assert checkpoint.differing_arrays(kept_arrays, dropped_arrays) == []
    assert kept_builds < dropped_builds == kept.rounds + 1  # the cache was used, then not


def test_checkpoints_are_written_every_n_rounds(monkeypatch, tmp_path):
    scenario = parse_scenario(SCENARIO)
    settings = scenario.run_settings(max_rounds=11)
    network = scenario.network()
    written = []
    real = checkpoint.save

    def save(path, scheduler, *args):
        written.append(scheduler.rounds)
        return real(path, scheduler, *args)

    monkeypatch.setattr(checkpoint, "save", save)
    for every, expected in ((4, [4, 8]), (0, [])):
        written.clear()
        scheduler = checkpoint.scheduler_for(scenario, network, settings)
        identity = checkpoint.identity(scenario, settings, network)
        result, _ = checkpoint.run_rounds(scheduler, tmp_path / "c.npz", identity, every=every)
        assert result.rounds == 11 and written == expected


@pytest.mark.parametrize(
    ("argv", "message"),
    [(["{scenario}", "--out", "{out}", "--checkpoint-every", "-1"],
      "--checkpoint-every -1: must be >= 0"),
     (["{scenario}", "--out", "{out}", "--resume", "elsewhere"],
      "a resumed run writes its results where its checkpoint is"),
     (["{scenario}"], "run needs a SCENARIO and --out DIR (or --resume DIR)")],
)  # fmt: skip
def test_bad_checkpoint_options_exit_2_with_one_line(argv, message, scenario_file, tmp_path):
    out = tmp_path / "out"
    argv = [a.format(scenario=scenario_file, out=out) for a in argv]
    code, _, err = call("run", *argv, "--no-figures")
    assert code == EXIT_INPUT and message in err and err.count("\n") == 1
    assert not out.exists()


def test_a_checkpoint_is_plain_arrays_and_json(tmp_path):
    scenario = parse_scenario(SCENARIO)
    settings = scenario.run_settings(max_rounds=3)
    network = scenario.network()
    scheduler = checkpoint.scheduler_for(scenario, network, settings)
    identity = checkpoint.identity(scenario, settings, network)
    checkpoint.run_rounds(scheduler, tmp_path / "c.npz", identity, every=1)
    with np.load(tmp_path / "c.npz", allow_pickle=False) as data:  # no pickles inside
        assert all(data[name].dtype != object for name in data.files)
        meta = json.loads(str(data["meta"]))
    assert meta["rounds"] == 3 and meta["identity"] == identity
    assert meta["identity"]["settings"]["max_rounds"] == 3
    assert [p.name for p in tmp_path.iterdir()] == ["c.npz"]  # no temporary file left


def test_resuming_other_settings_or_another_scenario_is_refused(scenario_file, tmp_path):
    out = tmp_path / "out"
    code, _, err = call("run", str(scenario_file), "--out", str(out), "--no-figures",
                        "--max-rounds", "4", "--checkpoint-every", "2")  # fmt: skip
    assert code == 0, err
    # a checkpoint of round 4 (as if the results had not been written)
    scenario = parse_scenario(SCENARIO, path=scenario_file, base_dir=scenario_file.parent)
    settings = scenario.run_settings(max_rounds=8)
    network = scenario.network()
    scheduler = checkpoint.scheduler_for(scenario, network, settings)
    identity = checkpoint.identity(scenario, settings, network)
    checkpoint.run_rounds(scheduler, out / checkpoint.CHECKPOINT, identity, every=5)
    assert checkpoint.load(out).rounds == 5
    before = (out / checkpoint.CHECKPOINT).read_bytes()
    code, _, err = call("run", "--resume", str(out), "--max-rounds", "9", "--no-figures")
    assert code == EXIT_INPUT and "other settings (max_rounds: 8 -> 9)" in err
    other = tmp_path / "other.toml"
    other.write_text(SCENARIO.replace("k = 2.0", "k = 2.5"))
    code, _, err = call("run", str(other), "--resume", str(out), "--no-figures")
    assert code == EXIT_INPUT and "another text" in err
    code, _, err = call("run", "--resume", str(tmp_path), "--no-figures")
    assert code == EXIT_INPUT and "no checkpoint.npz there" in err
    (tmp_path / "broken").mkdir()
    (tmp_path / "broken" / checkpoint.CHECKPOINT).write_bytes(before[: len(before) // 2])
    code, _, err = call("run", "--resume", str(tmp_path / "broken"), "--no-figures")
    assert code == EXIT_INPUT and "not a readable dynnet checkpoint" in err
    assert (out / checkpoint.CHECKPOINT).read_bytes() == before  # refusals change nothing
    code, _, err = call("run", "--resume", str(out), "--no-figures", "--quiet")
    assert code == 0, err
    assert read_results(out).report["rounds"] == 8


@pytest.mark.parametrize("drawn", ["in process", "by the figure processes"])
def test_a_signal_while_writing_results_checkpoints_the_finished_run(
    scenario_file, uninterrupted, tmp_path, monkeypatch, drawn
):
    """SIGTERM while the results are written (here: raised where the figures are drawn, or
    while the main process waits for the figure processes, as the signal handler would):
    nothing half-written, a checkpoint of the finished rounds, exit 143; the resumed run only
    writes the results."""
    pytest.importorskip("matplotlib")
    from dynnet.drawing import parallel

    def terminated(*args, **kwargs):
        raise checkpoint.Interrupted(signal.SIGTERM)

    if drawn == "in process":
        monkeypatch.setattr(parallel, "available", lambda: False)
        monkeypatch.setattr("dynnet.drawing.write_figures", terminated)
    else:
        if not parallel.available():
            pytest.skip("drawing in parallel needs fork and 2 cores")
        monkeypatch.setattr(parallel.ParallelFigures, "wait", terminated)
    out = tmp_path / "out"
    code, _, err = call("run", str(scenario_file), "--out", str(out), "--checkpoint-every", "0")
    assert code == 143 and "interrupted by SIGTERM after round" in err
    assert sorted(p.name for p in out.iterdir()) == [checkpoint.CHECKPOINT]
    assert checkpoint.load(out).state["status"] == "converged"
    code, _, err = call("run", "--resume", str(out), "--no-figures", "--quiet")
    assert code == 0, err
    assert checkpoint.differing_arrays(read_results(out).arrays, uninterrupted.arrays) == []


def test_signal_guard_defers_the_first_signal_and_not_the_second():
    before = signal.getsignal(signal.SIGTERM)
    with checkpoint.SignalGuard() as guard:
        os.kill(os.getpid(), signal.SIGTERM)
        assert guard.received == signal.SIGTERM
        with pytest.raises(checkpoint.Interrupted) as stopped:
            os.kill(os.getpid(), signal.SIGINT)
        assert stopped.value.signal == signal.SIGINT and stopped.value.checkpoint is None
    assert signal.getsignal(signal.SIGTERM) is before  # handlers put back


# --- status and exit status ----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("extra", "status", "code"),
    [((), "converged", 0), (("--max-rounds", "3"), "max_rounds", EXIT_NOT_CONVERGED),
     (("--alpha", "50"), "diverged", EXIT_NOT_CONVERGED)],
)  # fmt: skip
def test_require_converged_exits_3_unless_converged(extra, status, code, scenario_file, tmp_path):
    """The report says the status honestly; only --require-converged turns it into an exit
    status, and the results are written either way."""
    out = tmp_path / "out"
    argv = ["run", str(scenario_file), "--out", str(out), "--no-figures", "--quiet", *extra]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", StabilityWarning)  # alpha = 50 is meant to diverge
        assert call(*argv)[0] == 0
        assert read_results(out).report["status"] == status
        got, _, err = call(*argv, "--require-converged")
    assert got == code and read_results(out).report["status"] == status
    assert (f"not converged ({status})" in err) == (code != 0)


# --- atomic results ------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def small_result():
    scenario = parse_scenario(
        SCENARIO.replace('engine = "vectorized"', 'engine = "vectorized"\nmax_rounds = 2')
    )
    return scenario, scenario.run()


@pytest.mark.parametrize("fault", [RuntimeError("disk full"), KeyboardInterrupt(),
                                   checkpoint.Interrupted(signal.SIGTERM)],
                         ids=["error", "KeyboardInterrupt", "SIGTERM"])  # fmt: skip
def test_a_write_failing_midway_leaves_the_old_results_whole(fault, small_result, tmp_path,
                                                             monkeypatch):  # fmt: skip
    """A failure after state.npz is half written (an error, Ctrl-C, a signal): the old results
    directory is byte for byte as it was, and no partial or temporary directory remains."""
    scenario, result = small_result
    out = write_results(result, scenario, tmp_path / "out", 1.0, figures=False)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    real = np.savez_compressed

    def half_then_fail(file, **arrays):
        real(file, **dict(list(arrays.items())[:3]))
        raise fault

    monkeypatch.setattr(np, "savez_compressed", half_then_fail)
    with pytest.raises(type(fault)):
        write_results(result, scenario, out, 2.0, figures=False)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


def test_a_failed_swap_puts_the_old_results_back(small_result, tmp_path, monkeypatch):
    """The last step renames the old directory away, then the new one in: if that second rename
    fails, the old directory is renamed back."""
    scenario, result = small_result
    out = write_results(result, scenario, tmp_path / "out", 1.0, figures=False)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    real, calls = os.replace, []

    def second_fails(src, dst):
        calls.append((src, dst))
        if len(calls) == 2:
            raise OSError("rename failed")
        real(src, dst)

    monkeypatch.setattr(os, "replace", second_fails)
    with pytest.raises(OSError, match="rename failed"):
        write_results(result, scenario, out, 2.0, figures=False)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


def test_a_directory_holding_only_a_checkpoint_is_replaced_and_others_refused(
    small_result, tmp_path
):
    scenario, result = small_result
    out = tmp_path / "out"
    out.mkdir()
    (out / checkpoint.CHECKPOINT).write_bytes(b"x")
    write_results(result, scenario, out, 1.0, figures=False)
    assert not (out / checkpoint.CHECKPOINT).exists() and (out / "report.json").is_file()
    other = tmp_path / "notes"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    with pytest.raises(InputError, match="refusing to replace"):
        write_results(result, scenario, other, 1.0, figures=False)
