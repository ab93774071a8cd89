"""dynnet.run_scenario: the run job of ``dynnet run`` and of a study's cases, as a library (it
prints nothing; the command prints what it returns), and the one line of what stopped a run."""

from __future__ import annotations

import re
import signal
from pathlib import Path

import pytest

from dynnet.errors import InputError
from dynnet.files.checkpoint import Interrupted
from dynnet.files.results import read_results
from dynnet.run_scenario import ScenarioRun, failure, run_scenario


def test_a_run_writes_its_directory_returns_what_it_did_and_prints_nothing(
    small_scenario, tmp_path, capsys
):
    seen = []
    run = run_scenario(small_scenario, tmp_path / "out", figures=False, trace="none",
                       overrides={"max_rounds": 3, "engine": "vectorized"},
                       on_network=seen.append)  # fmt: skip
    assert isinstance(run, ScenarioRun) and capsys.readouterr() == ("", "")
    assert run.out == tmp_path / "out" and not run.direct and run.choice is None
    saved = read_results(run.out)
    assert saved.report["rounds"] == run.result.rounds <= 3
    assert saved.report["engine"] == "vectorized" and seen == [run.scenario]


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"trace_every": 0}, "--trace-every 0: must be >= 1"),
        ({"trace": "1,x"}, "--trace '1,x': must be all, none or node ids"),
        ({"checkpoint_every": -1}, "--checkpoint-every -1: must be >= 0"),
        ({"checkpoint_every": 5, "overrides": {"engine": "direct"}}, "nothing to checkpoint"),
    ],
)
def test_bad_input_is_an_input_error_and_leaves_nothing(small_scenario, tmp_path, kwargs,
                                                       message):  # fmt: skip
    with pytest.raises(InputError, match=re.escape(message)):
        run_scenario(small_scenario, tmp_path / "out", figures=False, **kwargs)
    assert not (tmp_path / "out").exists()


def test_each_way_a_run_stops_has_its_exit_status_and_one_line():
    assert failure(InputError("bad\n  value")) == (2, "error: bad value")
    assert failure(FileNotFoundError(2, "No such file", "x.toml")) == (
        2,
        "error: No such file: x.toml",
    )
    assert failure(MemoryError()) == (
        2, "error: out of memory: use coarser meshes or fewer interior points",
    )  # fmt: skip
    assert failure(ValueError("oops")) == (
        1, "internal error: ValueError: oops (run with --debug for the traceback)",
    )  # fmt: skip
    assert failure(ValueError("oops"), debug=True) == (1, "internal error: ValueError: oops")
    assert failure(KeyboardInterrupt()) == (130, "interrupted")
    status, line = failure(Interrupted(signal.SIGTERM, Path("d/checkpoint.npz"), 7))
    assert status == 143 and line == (
        "interrupted by SIGTERM after round 7: checkpoint written to d/checkpoint.npz; continue "
        "with: dynnet run --resume d"
    )
