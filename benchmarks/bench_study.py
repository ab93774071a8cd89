"""A study on 2 local workers against its cases one after another (issue 14: <= 0.6x). Not a test.

    python benchmarks/bench_study.py [--study paper-stiffness-overlap] [--workers 2]
                                     [--dynnet-run] [--keep DIR]

Each way runs as a fresh process (its imports counted), one after the other, into its own
temporary directory; the table gives each one's wall time and its ratio to the cases one after
another:

* ``one after another``: every case of the study run by :func:`dynnet.study.run_case` in one
  process, in the study's order (figures drawn in that process, as a study's workers draw them);
* ``study, N workers``: ``dynnet study NAME --out DIR --workers N``;
* with ``--dynnet-run``: every case as its own ``dynnet run CASE.toml --out DIR --quiet``
  process (what one would type by hand; its figures drawn in two more processes).

The last two columns are the CPU time of the way's processes and the CPU time the machine's
other processes used meanwhile (its busy time in /proc/stat less the way's own): on a shared
machine where the kernel shares the cores between sessions
(``/proc/sys/kernel/sched_autogroup_enabled``), a second worker gains nothing while another
session keeps a core busy, so only a run with that column near 0 measures the workers.

It checks that every way gave the same status and rounds for every case and prints the study's
table (status, rounds, solve s, the certificate, the max displacement of each
object).
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import platform
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

ONE_AFTER_ANOTHER = """
import sys, time
from pathlib import Path
from dynnet.study import load_study, run_case
study, out = load_study(sys.argv[1]), Path(sys.argv[2])
out.mkdir(parents=True, exist_ok=True)
for case in study.cases:
    toml = out / f"{case.name}.toml"
    toml.write_text(case.scenario.source, encoding="utf-8")
    job = {"toml": str(toml), "out": str(out / case.name), "figures": study.figures,
           "resume": False}
    record = run_case(job)
    assert record["state"] == "done", record
"""


def _busy_seconds() -> float | None:
    """CPU seconds the whole machine has been busy (all cores, from /proc/stat), or None."""
    try:
        fields = Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]
    except OSError:
        return None
    ticks = [int(x) for x in fields]
    idle = ticks[3] + ticks[4]  # idle and iowait
    return (sum(ticks[:8]) - idle) / os.sysconf("SC_CLK_TCK")


def _adopt_orphans() -> None:
    """Become the reaper of this process's orphaned descendants (Linux: PR_SET_CHILD_SUBREAPER),
    so that the CPU time of a study's worker processes is counted in its way's."""
    import ctypes

    try:
        ctypes.CDLL(None, use_errno=True).prctl(36, 1, 0, 0, 0)
    except (OSError, AttributeError):
        pass


def _timed(command: list[str], env: dict) -> tuple[float, float, float | None]:
    """``(wall seconds, its CPU seconds, CPU seconds that other processes used meanwhile)``: its
    own is its processes' user + system time, the others' the machine's busy time less it."""
    before, busy = resource.getrusage(resource.RUSAGE_CHILDREN), _busy_seconds()
    start = time.perf_counter()
    subprocess.run(command, env=env, check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - start
    while True:  # the orphans (the study's fork server, which reaped its workers): their time
        try:
            os.waitpid(-1, 0)
        except ChildProcessError:
            break
    after, busy_after = resource.getrusage(resource.RUSAGE_CHILDREN), _busy_seconds()
    ours = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    others = None if busy is None else max(0.0, busy_after - busy - ours)
    return wall, ours, others


def _outcomes(directories: dict[str, Path]) -> dict[str, tuple]:
    out = {}
    for name, directory in directories.items():
        report = json.loads((directory / "report.json").read_text())
        out[name] = (report["status"], report["rounds"])
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--study", default="paper-stiffness-overlap")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--keep", metavar="DIR", help="copy the study's directory here")
    parser.add_argument("--dynnet-run", action="store_true",
                        help="also every case as its own dynnet run process")  # fmt: skip
    args = parser.parse_args(argv)
    _adopt_orphans()
    sys.path.insert(0, str(ROOT))
    from dynnet.study import load_study

    study = load_study(args.study)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get(
        "PYTHONPATH", "")])}  # fmt: skip
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench-study-") as tmp:
        tmp = Path(tmp)
        serial = tmp / "serial"
        serial_env = {**env, "DYNNET_PARALLEL_FIGURES": "0"}  # as in a worker
        seconds = _timed([sys.executable, "-c", ONE_AFTER_ANOTHER, args.study, str(serial)],
                         serial_env)  # fmt: skip
        rows.append(("one after another (one process)", *seconds))
        outcomes = {"one after another": _outcomes({c.name: serial / c.name
                                                    for c in study.cases})}  # fmt: skip
        parallel = tmp / "study"
        seconds = _timed([sys.executable, "-m", "dynnet", "study", args.study, "--out",
                          str(parallel), "--workers", str(args.workers)], env)  # fmt: skip
        rows.append((f"dynnet study, {args.workers} local workers", *seconds))
        outcomes["study"] = _outcomes({c.name: parallel / "cases" / c.name for c in study.cases})
        if args.dynnet_run:
            by_hand = tmp / "by-hand"
            wall, cpu, others = 0.0, 0.0, 0.0
            for case in study.cases:
                toml = parallel / "cases" / f"{case.name}.toml"
                command = [sys.executable, "-m", "dynnet", "run", str(toml), "--out",
                           str(by_hand / case.name), "--quiet"]  # fmt: skip
                if not study.figures:
                    command.append("--no-figures")
                seconds, own, busy = _timed(command, env)
                wall, cpu = wall + seconds, cpu + own
                others = None if busy is None else (others or 0.0) + busy
            rows.append(("dynnet run per case (a process each)", wall, cpu, others))
            outcomes["dynnet run"] = _outcomes({c.name: by_hand / c.name for c in study.cases})
        with open(parallel / "table.csv", newline="") as file:
            table = list(csv.DictReader(file))
        if args.keep:
            shutil.copytree(parallel, args.keep, dirs_exist_ok=True)
    first = next(iter(outcomes.values()))
    same = all(o == first for o in outcomes.values())
    print(f"# {study.name}: {len(study.cases)} cases; {platform.processor() or platform.machine()}"
          f", {os.cpu_count()} cores, Python {platform.python_version()}\n")  # fmt: skip
    print("| way | wall s | / one after another | its CPU s | others' CPU s meanwhile |")
    print("|---|---:|---:|---:|---:|")
    for name, seconds, cpu, others in rows:
        busy = "?" if others is None else f"{others:.1f}"
        print(f"| {name} | {seconds:.1f} | {seconds / rows[0][1]:.2f} | {cpu:.1f} | {busy} |")
    print(f"\nsame status and rounds in every case, every way: {same}\n")
    columns = [c for c in table[0] if c not in ("error", "directory", "setup_s", "engine")
               and not c.startswith("certificate.")]  # fmt: skip
    print("| " + " | ".join(columns) + " |")
    print("|" + "---|" * len(columns))
    for row in table:
        cells = []
        for c in columns:
            value = row[c]
            try:
                number = float(value)
                value = value if c == "case" else f"{number:.4g}"
            except ValueError:
                pass
            cells.append(value)
        print("| " + " | ".join(cells) + " |")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
