"""Where the time of ``dynnet run paper --out DIR`` goes, figures included, before and after a
change. Not a test.

    python benchmarks/bench_figures.py [--before DIR] [--repeat 5]

Two tables, each measured in fresh processes, the two source trees interleaved run by run (a
noisy minute hits both; ``--before DIR`` is a dynnet source tree, e.g. ``/work/main`` or
``git archive OLD | tar -x -C DIR``; without it only this tree runs), medians of ``--repeat``:

* the command's phases in its main process (``dynnet.cli.main(["run", "paper", ...])`` with
  timers wrapped around the functions it calls): importing the command, loading the scenario
  (its imports: scipy.spatial), making the figure processes, building the network (trimesh's
  import and the meshes), solving, writing the results, and of that the wait for the figure
  processes after the solve (the figures' part of the critical path); and the whole, wall;
* each figure of ``dynnet run`` drawn alone in one warm process (matplotlib imported, all five
  drawn once first), CPU seconds, and matplotlib's import;
* the whole command as a subprocess (``python -m dynnet run paper --out DIR --quiet``): wall
  and CPU seconds (user + sys of it and of its figure processes, ``os.wait4``), with and
  without figures. On a loaded machine the CPU seconds are what the wall time follows.

benchmarks/bench_startup.py times the whole command as a subprocess (the interpreter's start
included).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

PHASES_CHILD = r"""
import json, shutil, sys, time
T0 = time.perf_counter()
import dynnet.cli as cli
phases = {"import dynnet.cli": time.perf_counter() - T0}
def timed(owner, name, label):
    original = getattr(owner, name, None)
    if original is None:  # an older tree without this function
        return
    def wrapper(*args, **kwargs):
        start = time.perf_counter()
        try:
            return original(*args, **kwargs)
        finally:
            phases[label] = phases.get(label, 0.0) + time.perf_counter() - start
    setattr(owner, name, wrapper)
import dynnet.scenarios as scenarios
import dynnet.scenarios.loader as loader
import importlib, os, dynnet  # noqa: E401
flat = not os.path.isdir(os.path.join(os.path.dirname(dynnet.__file__), "files"))  # before 30387bc
results = importlib.import_module("dynnet.results" if flat else "dynnet.files.results")
timed(loader, "load_scenario", "load the scenario")
scenarios.load_scenario = loader.load_scenario
timed(loader.Scenario, "network", "build the network")
import dynnet.run_scenario as run_scenario
timed(run_scenario, "figure_writer", "make the figure processes")
timed(run_scenario, "_solve_directly", "solve (direct)")
timed(run_scenario, "_run_rounds", "solve (rounds) + write")
timed(results, "write_results", "write the results")
try:
    from dynnet.drawing import parallel
    timed(parallel.ParallelFigures, "wait", "of it: wait for the figures")
except ImportError:
    pass
out = sys.argv[1]
shutil.rmtree(out, ignore_errors=True)
cli.main(["run", "paper", "--out", out, "--quiet"] + sys.argv[2:])
phases["whole (in process)"] = time.perf_counter() - T0
print(json.dumps(phases))
"""

FIGURES_CHILD = r"""
import json, sys, time
start = time.process_time()
import matplotlib.figure, matplotlib.backends.backend_agg  # noqa: E401
costs = {"import matplotlib": time.process_time() - start}
import importlib, os, dynnet  # noqa: E401
from dynnet.drawing import figures
flat = not os.path.isdir(os.path.join(os.path.dirname(dynnet.__file__), "files"))  # before 30387bc
results = importlib.import_module("dynnet.results" if flat else "dynnet.files.results")
read_results = results.read_results
res = read_results(sys.argv[1])
figures.write_figures(res, sys.argv[2])  # warm: every figure's imports, fonts, caches
for name in figures.FIGURE_FILES:
    start = time.process_time()
    figures.write_figures(res, sys.argv[2], [name])
    costs[name] = time.process_time() - start
print(json.dumps(costs))
"""


def child(code: str, tree: Path, *argv: str) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree))
    done = subprocess.run([sys.executable, "-c", code, *argv], env=env, capture_output=True,
                          text=True, check=False, cwd=tempfile.gettempdir())  # fmt: skip
    if done.returncode != 0:
        raise SystemExit(f"{tree}: exit {done.returncode}\n{done.stderr[-3000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def whole(tree: Path, out: Path, *extra: str) -> dict:
    """Wall and CPU seconds of the command in a fresh process (its figure processes included)."""
    import shutil
    import time

    shutil.rmtree(out, ignore_errors=True)
    env = dict(os.environ, PYTHONPATH=str(tree))
    start = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "dynnet", "run", "paper", "--out", str(out),
                             "--quiet", *extra], env=env, cwd=tempfile.gettempdir(),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)  # fmt: skip
    stderr = proc.stderr.read()
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - start
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"{tree}: dynnet run paper failed\n{stderr.decode()[-3000:]}")
    label = "with figures" if not extra else "--no-figures"
    return {f"{label}: wall": wall, f"{label}: CPU": usage.ru_utime + usage.ru_stime}


def table(title: str, unit: str, runs: dict, trees: list[str]) -> list[str]:
    keys = list(dict.fromkeys(k for tree in trees for run in runs[tree] for k in run))
    head = f"| {title} | " + " | ".join(f"{tree} ({unit})" for tree in trees)
    rule = "|---|" + "---:|" * len(trees)
    if len(trees) == 2:
        head, rule = head + " | after / before", rule + "---:|"
    lines = [head + " |", rule]
    for key in keys:
        medians = []
        for tree in trees:
            values = [run[key] for run in runs[tree] if key in run]
            medians.append(statistics.median(values) if values else None)
        cells = ["" if m is None else f"{m:.3f}" for m in medians]
        if len(trees) == 2:
            ok = None not in medians and medians[0] > 0
            cells.append(f"{medians[1] / medians[0]:.2f}x" if ok else "")
        lines.append(f"| {key} | " + " | ".join(cells) + " |")
    return lines


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", type=Path, help="a dynnet source tree to compare against")
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args(argv)
    trees = {"after": ROOT} if args.before is None else {"before": args.before, "after": ROOT}
    names = list(trees)
    with tempfile.TemporaryDirectory() as work:
        work = Path(work)
        phases = {name: [] for name in names}
        costs = {name: [] for name in names}
        commands = {name: [] for name in names}
        for _ in range(args.repeat):
            for extra in ((), ("--no-figures",)):
                for name, tree in trees.items():
                    commands[name].append(whole(tree, work / f"whole-{name}", *extra))
            for name, tree in trees.items():
                phases[name].append(child(PHASES_CHILD, tree, str(work / f"run-{name}")))
            for name, tree in trees.items():
                costs[name].append(child(FIGURES_CHILD, tree, str(work / f"run-{name}"),
                                         str(work / f"figures-{name}")))  # fmt: skip
    load = " ".join(f"{x:.1f}" for x in os.getloadavg())
    print(f"python {platform.python_version()}, {os.cpu_count()} cpus, load {load}; "
          f"medians of {args.repeat}, trees interleaved: "
          + ", ".join(f"{n} = {t}" for n, t in trees.items()) + "\n")  # fmt: skip
    print("\n".join(table("`dynnet run paper --out DIR`, main process", "wall s", phases,
                          names)))  # fmt: skip
    print()
    print("\n".join(table("one figure in a warm process", "CPU s", costs, names)))
    print()
    merged = {name: [{k: v for run in commands[name][i : i + 2] for k, v in run.items()}
                     for i in range(0, len(commands[name]), 2)] for name in names}  # fmt: skip
    print("\n".join(table("`python -m dynnet run paper --out DIR --quiet`", "s", merged, names)))


if __name__ == "__main__":
    main()
