"""Progress of the command's long operations: shown on a terminal (a pseudo-terminal here), one
self-overwriting line that is cleared at the end; silent when stderr is not a terminal and in CI."""

from __future__ import annotations

import io
import os
import pty
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from dynnet.cli import main
from dynnet.files.trace import Trace
from dynnet.progress import TerminalProgress, in_ci, wanted

ROOT = Path(__file__).resolve().parents[1]


def in_terminal(*argv, ci: bool = False) -> tuple[int, str, str]:
    """``dynnet ARGV`` with stderr on a pseudo-terminal: (exit status, stdout, what the terminal
    received)."""
    master, slave = pty.openpty()
    env = {k: v for k, v in os.environ.items() if k != "CI"}
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    if ci:
        env["CI"] = "true"
    received = bytearray()

    def read() -> None:
        while True:
            try:
                chunk = os.read(master, 4096)
            except OSError:  # the terminal closed
                return
            if not chunk:
                return
            received.extend(chunk)

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        done = subprocess.run([sys.executable, "-m", "dynnet", *argv], stdout=subprocess.PIPE,
                              stderr=slave, env=env, timeout=300, text=True)  # fmt: skip
    finally:
        os.close(slave)
    reader.join(timeout=10)
    os.close(master)
    return done.returncode, done.stdout, received.decode(errors="replace")


@pytest.fixture(scope="module")
def long_run(tmp_path_factory):
    """A traced run long enough that its export and animation take several tenths of a second."""
    out = tmp_path_factory.mktemp("progress") / "run"
    assert main(["run", "two-spheres", "--out", str(out), "--no-figures", "--quiet",
                 "--engine", "vectorized", "--max-rounds", "15"]) == 0  # fmt: skip
    return out


def test_export_counts_its_files_on_a_terminal_and_clears_the_line(long_run, tmp_path):
    code, out, terminal = in_terminal("export", str(long_run), "--format", "vtu", "--out",
                                      str(tmp_path / "vtk"))  # fmt: skip
    assert code == 0, terminal
    files = len(out.splitlines())  # one "wrote" line per file, the .pvd last
    lines = [part.strip() for part in terminal.split("\r") if part.strip()]
    assert lines and all(line.startswith("dynnet export: ") for line in lines), lines[:3]
    assert lines[-1].startswith(f"dynnet export: {files - 1}/{files - 1} (100 %)")
    assert terminal.endswith("\r")  # cleared: the command's own output follows on a clean line


def test_the_animation_counts_its_frames(long_run, tmp_path):
    code, _, terminal = in_terminal("plot", str(long_run), "--animate", "--out", str(tmp_path))
    assert code == 0, terminal
    lines = [part.strip() for part in terminal.split("\r") if part.strip()]
    frames = len(Trace.load(long_run / "trace.npz").rounds)
    assert lines[-1].startswith(f"dynnet plot: rounds.gif frame: {frames}/{frames} (100 %)")


def test_view_shows_the_time_it_takes(long_run, tmp_path):
    code, out, terminal = in_terminal("view", str(long_run), "--out", str(tmp_path / "v.html"))
    assert code == 0 and out.strip() == str(tmp_path / "v.html")
    assert "dynnet view: building the page" in terminal and terminal.endswith("\r")


def test_run_shows_its_rounds_on_a_terminal(tmp_path):
    code, out, terminal = in_terminal("run", "two-spheres", "--out", str(tmp_path / "r"),
                                      "--no-figures", "--engine", "vectorized",
                                      "--max-rounds", "40")  # fmt: skip
    assert code == 0 and "\rround " in terminal and "max penetration" in terminal
    assert " rounds (vectorized) in " in out


def test_in_ci_or_off_a_terminal_nothing_is_shown(long_run, tmp_path):
    for argv in (("export", str(long_run), "--format", "vtu", "--out", str(tmp_path / "a")),
                 ("view", str(long_run), "--out", str(tmp_path / "v.html")),
                 ("run", "two-spheres", "--out", str(tmp_path / "r"), "--no-figures",
                  "--engine", "vectorized", "--max-rounds", "15")):  # fmt: skip
        code, _, terminal = in_terminal(*argv, ci=True)
        assert code == 0 and "\r" not in terminal, terminal[:200]
    err = io.StringIO()
    assert main(["export", str(long_run), "--format", "vtu", "--out", str(tmp_path / "b")],
                stdout=io.StringIO(), stderr=err) == 0  # fmt: skip
    assert err.getvalue() == ""


def test_ci_is_read_from_the_environment_as_ci_services_set_it():
    assert in_ci({"CI": "true"}) and in_ci({"CI": "1"}) and in_ci({"CI": "yes"})
    assert not in_ci({}) and not in_ci({"CI": "false"}) and not in_ci({"CI": "0"})
    assert not wanted(io.StringIO(), environ={})
    stream = io.StringIO()
    bar = TerminalProgress(stream, "x", active=False)
    bar(1, 2)
    with bar.ticking("waiting"):
        pass
    assert stream.getvalue() == ""
