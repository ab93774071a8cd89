"""Start-up and per-run costs of the ``dynnet`` command, before and after a change. Not a test.

    python benchmarks/bench_startup.py [--before DIR] [--repeat 7] [--commands NAME ...]
                                       [--large F] [--large-rounds N] [--importtime]
                                       [--profile] [--bytecode]

Every command runs as a fresh process (the installed ``dynnet`` script, so the interpreter's
start and every import are counted), ``--repeat`` times, and the table gives the median wall
time and every run. With ``--before DIR`` (a source tree of dynnet, e.g. from
``git archive OLD | tar -x -C DIR``) each command also runs with ``PYTHONPATH=DIR``, which makes
that tree's package the one imported; the two are interleaved run by run (a noisy minute hits
both) and the last column is after / before. The commands (``--commands``, default all but
``large``):

* ``interpreter``: ``python -c pass``;
* ``help``, ``version``: ``dynnet --help``, ``dynnet --version``;
* ``error``: ``dynnet run missing.toml --out DIR``, a scenario file that does not exist (exit 2);
* ``import``, ``import-cli``: ``python -c 'import dynnet'`` and ``'import dynnet.cli'``;
* ``paper-no-figures``, ``paper``: ``dynnet run paper --out DIR --quiet``, without and with the
  five figures;
* ``large`` (with ``--large F``): the paper's scene refined by the linear factor ``F`` as a
  scenario file (benchmarks/bench_scaling.py's scene: ``32 F`` segments and rings, ``16 F``
  cube divisions, interior spacing ``11.25 / F^(2/3)``; F = 6.25 gives 100,004 surface
  vertices) run with ``--no-figures --max-rounds N`` (``--large-rounds``, default 20): build,
  ``Scheduler()``, N rounds and the results; its peak RSS is reported too.

``--bytecode`` first compiles each tree's ``dynnet/`` in place (``python -m compileall``, into
its ``__pycache__``), as an installed package is: its modules are then read as bytecode, even
under ``PYTHONDONTWRITEBYTECODE=1``, instead of compiled from source in every run.

``--importtime`` adds the largest imports (``python -X importtime``) of ``dynnet --help`` and of
the ``error`` command; ``--profile`` the top of a cProfile of ``dynnet run paper --out DIR``
(the main process; the figure processes are forked and not profiled).
"""

from __future__ import annotations

import argparse
import io
import os
import platform
import pstats
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TREES = ("before", "after")


def scenario_text(scale: float) -> str:
    """The TOML of bench_scaling.py's scene at linear resolution ``scale`` (see the doc)."""
    n = max(3, round(32 * scale))
    spacing = 11.25 / scale ** (2.0 / 3.0)
    interior = (f"interior = {{ grid = {spacing!r}, offset = [{spacing / 2!r}, {spacing / 2!r}, "
                f"{spacing / 2!r}], margin = {0.45 * spacing!r} }}")  # fmt: skip
    return f"""name = "paper-x{scale:g}"
description = "the paper's scene refined {scale:g}x (benchmarks/bench_startup.py)"
edge_rule = "tetrahedra"

[solver]
max_rounds = 1000

[[objects]]
name = "sphere"
mesh = {{ primitive = "uv-sphere", radius = 45.0, segments = {n}, rings = {n} }}
translation = [0.0, 0.0, -29.7]
material = {{ k = 3.0, h = 0.0 }}
fixed = "z <= -29.7"
{interior}

[[objects]]
name = "cube"
mesh = {{ primitive = "box", edge = 90.0, divisions = {max(1, round(16 * scale))} }}
translation = [0.0, 0.0, 45.0]
material = {{ k = 1.0, h = 0.0 }}
fixed = "z >= 45.0"
{interior}
"""


def _environment(tree: str, before: Path | None, work: Path) -> dict:
    """The environment of a child importing ``tree``'s dynnet; it runs in ``work`` (a child's
    current directory comes first on ``python -c``'s path: not a source tree's)."""
    env = dict(os.environ)
    source = ROOT if tree == "after" else before
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(source), env.get("PYTHONPATH")]))
    env["BENCH_CWD"] = str(work)
    return env


def _dynnet() -> list[str]:
    """The installed ``dynnet`` script beside this interpreter, else ``python -m dynnet``."""
    script = Path(sys.executable).parent / "dynnet"
    return [str(script)] if script.is_file() else [sys.executable, "-m", "dynnet"]


def commands(work: Path, args) -> dict[str, tuple[list[str], tuple[int, ...]]]:
    """``{name: (argv, accepted exit codes)}``; ``work`` holds the output directories."""
    python, dynnet, out = [sys.executable], _dynnet(), str(work / "out")
    table = {
        "interpreter": (python + ["-c", "pass"], (0,)),
        "help": (dynnet + ["--help"], (0,)),
        "version": (dynnet + ["--version"], (0,)),
        "error": (dynnet + ["run", str(work / "missing.toml"), "--out", out], (2,)),
        "import": (python + ["-c", "import dynnet"], (0,)),
        "import-cli": (python + ["-c", "import dynnet.cli"], (0,)),
        "paper-no-figures": (
            dynnet + ["run", "paper", "--out", out, "--quiet", "--no-figures"],
            (0,),
        ),  # fmt: skip
        "paper": (dynnet + ["run", "paper", "--out", out, "--quiet"], (0,)),
    }
    if args.large is not None:
        scene = work / f"paper-x{args.large:g}.toml"
        scene.write_text(scenario_text(args.large))
        table["large"] = (dynnet + ["run", str(scene), "--out", out, "--quiet", "--no-figures",
                                    "--max-rounds", str(args.large_rounds)], (0,))  # fmt: skip
    return table


def timed(argv: list[str], accepted: tuple[int, ...], env: dict) -> tuple[float, float]:
    """``(wall s, peak RSS MB)`` of one run of ``argv`` (``os.wait4``: this child's own peak)."""
    start = time.perf_counter()
    proc = subprocess.Popen(
        argv, env=env, cwd=env["BENCH_CWD"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
    )
    stderr = proc.stderr.read()
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - start
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode not in accepted:
        raise SystemExit(f"{' '.join(argv)}: exit {proc.returncode}\n{stderr.decode()}")
    return wall, usage.ru_maxrss / 1024.0


def timing_table(args, work: Path) -> list[str]:
    trees = TREES if args.before is not None else ("after",)
    table = commands(work, args)
    names = [n for n in args.commands if n in table]
    if args.large is not None and "large" not in names:
        names.append("large")
    runs = {(name, tree): [] for name in names for tree in trees}
    for _ in range(args.repeat):
        for name in names:
            argv, accepted = table[name]
            for tree in trees:
                shutil.rmtree(work / "out", ignore_errors=True)
                runs[name, tree].append(
                    timed(argv, accepted, _environment(tree, args.before, work))
                )
    head = "| command | " + " | ".join(f"{t} median s" for t in trees)
    rule = "|---|" + "---:|" * len(trees)
    if len(trees) == 2:
        head, rule = head + " | after / before", rule + "---:|"
    head, rule = head + " | runs s | peak RSS MB |", rule + "---|---:|"
    lines = [f"wall time of fresh processes, median of {args.repeat} (interleaved)", "", head, rule]
    for name in names:
        medians = [statistics.median(w for w, _ in runs[name, t]) for t in trees]
        cells = [f"{m:.3f}" for m in medians]
        if len(trees) == 2:
            cells.append(f"{medians[1] / medians[0]:.2f}x")
        every = "; ".join(f"{t}: " + ", ".join(f"{w:.2f}" for w, _ in runs[name, t])
                          for t in trees)  # fmt: skip
        rss = " / ".join(f"{statistics.median(r for _, r in runs[name, t]):.0f}" for t in trees)
        label = " ".join(table[name][0][1 if table[name][0][0] == sys.executable else 0 :])
        label = label.replace(str(work), "WORK").replace(str(Path(sys.executable).parent) + "/", "")
        lines.append(f"| {name}: `{label}` | {' | '.join(cells)} | {every} | {rss} |")
    return lines


def importtime(argv: list[str], env: dict, count: int) -> list[tuple[float, str]]:
    """The ``count`` largest cumulative imports of ``argv``: packages where first imported (at
    any depth) and dynnet's own modules."""
    command = [sys.executable, "-X", "importtime", *argv]
    proc = subprocess.run(
        command, env=env, cwd=env["BENCH_CWD"], capture_output=True, text=True, check=False
    )
    rows = []
    for line in proc.stderr.splitlines():
        match = re.match(r"import time:\s+(\d+) \|\s+(\d+) \|( *)(\S+)", line)
        if match and ("." not in match.group(4) or match.group(4).startswith("dynnet")):
            rows.append((int(match.group(2)) / 1e6, match.group(4)))
    return sorted(rows, reverse=True)[:count]


def importtime_lines(args, work: Path) -> list[str]:
    trees = TREES if args.before is not None else ("after",)
    missing = str(work / "missing.toml")
    cases = {
        "dynnet --help": ["-m", "dynnet", "--help"],
        "dynnet run missing.toml --out DIR": ["-m", "dynnet", "run", missing, "--out",
                                              str(work / "out")],
    }  # fmt: skip
    lines = []
    for label, argv in cases.items():
        for tree in trees:
            rows = importtime(argv, _environment(tree, args.before, work), 12)
            lines += ["", f"largest imports of `{label}` ({tree}; -X importtime, cumulative s):",
                      "", "| cumulative s | module |", "|---:|---|"]  # fmt: skip
            lines += [f"| {t:.3f} | {name} |" for t, name in rows]
    return lines


def profile_lines(args, work: Path, count: int = 25) -> list[str]:
    trees = TREES if args.before is not None else ("after",)
    lines = []
    for tree in trees:
        stats_file = work / f"profile-{tree}.out"
        shutil.rmtree(work / "out", ignore_errors=True)
        argv = [sys.executable, "-m", "cProfile", "-o", str(stats_file), "-m", "dynnet", "run",
                "paper", "--out", str(work / "out"), "--quiet"]  # fmt: skip
        env = _environment(tree, args.before, work)
        subprocess.run(argv, env=env, cwd=work, check=True, capture_output=True)
        for order in ("cumulative", "tottime"):
            stream = io.StringIO()
            stats = pstats.Stats(str(stats_file), stream=stream)
            stats.sort_stats(order).print_stats(count)
            rows = [line for line in stream.getvalue().splitlines()
                    if re.match(r"\s*[\d/]+\s+\d", line)]  # fmt: skip
            lines += ["", f"cProfile of `dynnet run paper --out DIR` ({tree}), top {count} by "
                      f"{order} (calls, own s, cumulative s, function):", "",
                      "| calls | own s | cum s | function |", "|---:|---:|---:|---|"]  # fmt: skip
            for line in rows:
                calls, own, _, cum, _, where = line.split(None, 5)
                where = re.sub(r".*site-packages/", "", where.replace(str(ROOT) + "/", ""))
                if args.before is not None:
                    where = where.replace(str(args.before) + "/", "")
                lines.append(f"| {calls} | {own} | {cum} | `{where}` |")
    return lines


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", type=Path, help="a dynnet source tree to compare against")
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--commands", nargs="+",
                        default=["interpreter", "help", "version", "error", "import",
                                 "import-cli", "paper-no-figures", "paper"])  # fmt: skip
    parser.add_argument("--large", type=float, metavar="F", help="also the scene refined F x")
    parser.add_argument("--large-rounds", type=int, default=20, metavar="N")
    parser.add_argument("--importtime", action="store_true")
    parser.add_argument("--profile", action="store_true")
    parser.add_argument("--bytecode", action="store_true",
                        help="compile each tree's dynnet/ first (as installed)")  # fmt: skip
    args = parser.parse_args(argv)
    if args.before is not None:
        args.before = args.before.resolve()
    if args.bytecode:
        for tree in filter(None, (ROOT, args.before)):
            subprocess.run([sys.executable, "-m", "compileall", "-q", str(tree / "dynnet")],
                           check=True, stdout=subprocess.DEVNULL)  # fmt: skip
    print(f"python {platform.python_version()}, {os.cpu_count()} cpus, load "
          f"{' '.join(f'{x:.1f}' for x in os.getloadavg())}, PYTHONDONTWRITEBYTECODE="
          f"{os.environ.get('PYTHONDONTWRITEBYTECODE', '(unset)')}"
          f"{', dynnet compiled first' if args.bytecode else ''}", flush=True)  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        print("\n".join(timing_table(args, work)), flush=True)
        if args.importtime:
            print("\n".join(importtime_lines(args, work)), flush=True)
        if args.profile:
            print("\n".join(profile_lines(args, work)), flush=True)


if __name__ == "__main__":
    main()
