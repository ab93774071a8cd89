"""Step-size rules to convergence on the paper's scene, and the whole ``dynnet run`` command.

    python benchmarks/bench_steps.py [--max-rounds 3000] [--repeat 3] [--scenes paper rigid]
                                     [--fractions 1.02 0.99 0.95 0.9 0.8] [--no-cli] [--no-steps]

Part 1 (issue 4, "rounds and wall time to converge"). For the paper's scene
(``dynnet.meshes.paper_scene()``, Figure 6) and its rigid-sphere variant (Figure 7), the default
converging mode on the vectorised engine with only the step rule changed:

* ``alpha = 0.1``, no momentum: the paper's choice
  (``options={"momentum": 0.0, "step": "schedule"}, alpha=0.1``);
* constant ``alpha = c * 2 / lambda_max``, no momentum, for each ``c`` of ``--fractions``
  (``lambda_max`` from ``dynnet.solve.stability.spectrum`` with the mode's internal weights); the
  fastest one that converges is "the best constant alpha" the ratios refer to;
* the paper's gamma/beta schedule ``alpha = gamma^(beta chi3 + 1)``, no momentum
  (``gamma = 0.08`` with a few small ``beta``);
* adaptive (``options={"step": "adaptive"}``), with the default momentum and without;
* accelerated: the default (heavy-ball momentum 0.7 with the spectrum's "auto" step);
* ``options={"momentum": "auto"}``: Polyak's heavy-ball momentum from the spectrum;
* the direct solver (``engine="direct"``).

Per row: rounds (outer iterations for the direct solver), the wall time of ``dynnet.run`` (from
the built network: the spectrum's eigen-solves, detection and rounds included; the median of
``--repeat`` runs for the rows that take under 5 s, one run otherwise), the status, the final
max penetration / eps1 and max mobile force / eps2 (both < 1 when converged), the checker
(``dynnet.testing.check_all`` on the converged state with the run's eps1 and eps2) and the ratio
of the best constant alpha's rounds to the row's (the target is >= 5x, stretch 10x). A run that
hits ``--max-rounds`` gives a lower bound (">=").

``--one-thread`` runs BLAS on one thread (here and in part 2's subprocesses): on a shared 2-core
machine OpenBLAS's second thread mostly waits for a core, and a direct solve that takes 0.3 s
can take seconds.

Part 2: ``python -m dynnet run paper --out DIR`` as a subprocess (start-up, network, run, results
and figures included; target <= 3 s), with and without ``--no-figures``, median of ``--repeat``;
then where its time goes: the interpreter, importing ``dynnet.cli`` and what the command imports
(``-X importtime``: the largest imports), and, in one fresh process running ``dynnet.cli.main``,
the phases (load the scenario, build the network, run, write state + report, the report's surface
crossings, the figures) and the functions that take longest (cProfile).
"""

from __future__ import annotations

import os
import sys

if "--one-thread" in sys.argv:  # before numpy loads
    for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[_name] = "1"

import argparse
import json
import platform
import re
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

SLOW = 5.0  # rows slower than this (s) are run once


def network(rigid: bool):
    from dynnet import DynamicNetwork
    from dynnet.meshes import paper_scene

    return DynamicNetwork.from_meshes(paper_scene(rigid_sphere=rigid))


def limit_of(rigid: bool) -> tuple[float, object]:
    """``2 / lambda_max`` of the converging mode's weighted mobile Laplacian."""
    from dynnet.solve.modes import resolve
    from dynnet.solve.scheduler import internal_weights
    from dynnet.solve.stability import spectrum

    net = network(rigid)
    weights = internal_weights(net, resolve("converging")["internal_weights"])
    found = spectrum(net, weights)
    return found.alpha_limit, found


def variants(limit: float, fractions) -> list[tuple[str, str, dict]]:
    """(group, label, run keywords) of every row."""
    plain = {"momentum": 0.0, "step": "schedule"}
    rows = [("paper", "alpha = 0.1, no momentum (the paper)", dict(options=plain, alpha=0.1))]
    for c in fractions:
        group = "constant" if c < 1 else "above"  # above the limit: expected to diverge
        rows.append((group, f"alpha = {c:g} x 2/lambda_max = {c * limit:.4f}, no momentum",
                     dict(options=plain, alpha=c * limit)))  # fmt: skip
    for gamma, beta in ((0.08, 0.0), (0.08, 1e-4), (0.08, 1e-3)):
        rows.append(("schedule", f"gamma = {gamma:g}, beta = {beta:g}, no momentum",
                     dict(options=plain, gamma=gamma, beta=beta)))  # fmt: skip
    rows += [
        ("adaptive", "adaptive, momentum 0.7", dict(options={"step": "adaptive"})),
        ("adaptive", "adaptive, no momentum",
         dict(options={"step": "adaptive", "momentum": 0.0})),
        ("accelerated", "default: momentum 0.7, auto step", {}),
        ("accelerated", "momentum 'auto', auto step", dict(options={"momentum": "auto"})),
        ("direct", "direct solver (engine='direct')", dict(engine="direct")),
    ]  # fmt: skip
    return rows


def solve(rigid: bool, kwargs: dict, max_rounds: int):
    import warnings

    import dynnet

    net = network(rigid)
    call = dict(engine="vectorized", max_rounds=max_rounds)
    call.update(kwargs)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # StabilityWarning: the rows above the limit are meant
        start = time.perf_counter()
        result = dynnet.run(net, **call)
        wall = time.perf_counter() - start
    return result, wall


def check(result) -> str:
    if not result.converged:
        return "-"
    from dynnet.testing.checks.report import check_all
    from dynnet.testing.checks.state import state_from_run

    try:
        report = check_all(state_from_run(result), result.eps1, result.eps2)
    except Exception as error:  # noqa: BLE001 - reported in the table
        return f"error: {type(error).__name__}"
    failed = [r.name for r in report.results if not r.ok]
    return "pass" if not failed else "fail: " + ", ".join(failed)


def _ratio(rounds: int, status: str, best: tuple[int, bool] | None) -> str:
    if best is None or rounds == 0:
        return "-"
    best_rounds, best_converged = best
    if status != "converged":
        return "-"
    bound = "" if best_converged else ">= "
    return f"{bound}{best_rounds / rounds:.1f}x"


def steps_table(args) -> str:
    lines = []
    for scene in args.scenes:
        rigid = scene == "rigid"
        limit, found = limit_of(rigid)
        title = "paper-rigid-sphere (Figure 7)" if rigid else "paper (Figure 6)"
        lines += ["", f"### {title}: lambda_max = {found.lambda_max:.4g}, lambda_min = "
                  f"{found.lambda_min:.4g}, 2/lambda_max = {limit:.4f}, heavy-ball mu = "
                  f"{found.heavy_ball_mu:.4f}, max_rounds = {args.max_rounds}", ""]  # fmt: skip
        rows = []
        for group, label, kwargs in variants(limit, args.fractions):
            result, wall = solve(rigid, kwargs, args.max_rounds)
            walls = [wall]
            if wall < SLOW:
                for _ in range(args.repeat - 1):
                    again, w = solve(rigid, kwargs, args.max_rounds)
                    assert again.rounds == result.rounds, "rounds differ between repeats"
                    walls.append(w)
            r = result
            pen = r.max_penetration / r.eps1
            force = r.max_residual_force / r.eps2
            step = r.settings.get("step", "-")
            rows.append((group, label, r.rounds, statistics.median(walls), len(walls), r.status,
                         pen, force, check(r), step))  # fmt: skip
            print(f"  {scene}: {label}: {r.status} in {r.rounds} rounds, "
                  f"{statistics.median(walls):.2f} s", file=sys.stderr, flush=True)  # fmt: skip
        constant = [row for row in rows if row[0] in ("constant", "paper", "above")]
        converged = [row for row in constant if row[5] == "converged"]
        if converged:
            best_row = min(converged, key=lambda row: row[2])
            best = (best_row[2], True)
        else:  # none converged: the rounds limit is a lower bound of the best one's rounds
            stable = [row for row in constant if row[5] == "max_rounds" and row[0] == "constant"]
            best_row = stable[0] if stable else None
            best = (args.max_rounds, False) if stable else None
        lines += [
            "| rule | rounds | wall s | status | max pen / eps1 | max force / eps2 | checker | "
            "best constant rounds / rounds | step |",
            "|---|---:|---:|---|---:|---:|---|---:|---|",
        ]
        for _group, label, rounds, wall, n, status, pen, force, checked, step in rows:
            mark = " (best constant)" if best_row is not None and label == best_row[1] else ""
            runs = "" if n > 1 else " (1 run)"
            lines.append(
                f"| {label}{mark} | {rounds} | {wall:.3f}{runs} | {status} | {pen:.3g} | "
                f"{force:.3g} | {checked} | {_ratio(rounds, status, best)} | {step} |"
            )
    return "\n".join(lines)


# --- part 2: the command -------------------------------------------------------------------------


def _env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")]))
    return env


def _time_command(argv: list[str]) -> float:
    start = time.perf_counter()
    subprocess.run(argv, check=True, env=_env(), capture_output=True)
    return time.perf_counter() - start


PHASES_SCRIPT = r"""
import cProfile, io, json, os, pstats, sys, time
t0 = time.perf_counter()
import dynnet.cli
t_import = time.perf_counter() - t0
clock = {}
def timed(owner, name, key):
    function = getattr(owner, name)
    def wrapper(*a, **k):
        start = time.perf_counter()
        try:
            return function(*a, **k)
        finally:
            clock[key] = clock.get(key, 0.0) + time.perf_counter() - start
    setattr(owner, name, wrapper)
import dynnet.scenarios, dynnet.scenarios.loader as loader, dynnet.files.results as results
import dynnet.drawing as drawing, dynnet.drawing.figures as figures
timed(dynnet.scenarios, "load_scenario", "load scenario")
timed(loader.Scenario, "network", "build network")
timed(loader.Scenario, "run", "run (solve)")
timed(results, "write_results", "write results (all)")
timed(results, "state_arrays", "  state arrays")
timed(results, "_crossings", "  report: surface crossings")
timed(drawing, "write_figures", "  figures")
timed(figures, "new_axes", "    figure axes (the first imports matplotlib)")
argv = ["run", "paper", "--out", sys.argv[1], "--quiet"] + sys.argv[2:]
profile = cProfile.Profile() if os.environ.get("BENCH_PROFILE") else None
start = time.perf_counter()
if profile:
    profile.enable()
code = dynnet.cli.main(argv)
if profile:
    profile.disable()
t_main = time.perf_counter() - start
text = ""
if profile:
    stream = io.StringIO()
    pstats.Stats(profile, stream=stream).sort_stats("cumulative").print_stats(400)
    text = stream.getvalue()
print(json.dumps({"import dynnet.cli": t_import, "cli.main": t_main, "code": code,
                  "phases": clock, "profile": text}))
"""


def _phases(out: str, extra: list[str], profile: bool = False) -> dict:
    env = _env()
    if profile:
        env["BENCH_PROFILE"] = "1"
    proc = subprocess.run(
        [sys.executable, "-c", PHASES_SCRIPT, out, *extra],
        env=env, capture_output=True, text=True, check=True,
    )  # fmt: skip
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _importtime(argv: list[str]) -> list[tuple[float, str]]:
    """(cumulative s, module) of the top-level imports of a run, largest first."""
    proc = subprocess.run([sys.executable, "-X", "importtime", *argv], env=_env(),
                          capture_output=True, text=True, check=True)  # fmt: skip
    rows = []
    for line in proc.stderr.splitlines():
        m = re.match(r"import time:\s+(\d+) \|\s+(\d+) \|( *)(\S+)", line)
        if m:
            rows.append((int(m.group(2)) / 1e6, len(m.group(3)), m.group(4)))
    # packages (where their first import pays for them, at any depth) and dynnet's own modules;
    # a module's cumulative time includes what it imports, so nested rows overlap
    top = [(t, name) for t, depth, name in rows if "." not in name or name.startswith("dynnet")]
    return sorted(top, reverse=True)


def _profile_lines(text: str, count: int = 40) -> list[str]:
    """The cProfile rows worth reading: dynnet's functions and the heavy library calls."""
    out = []
    for line in text.splitlines():
        parts = line.split(None, 5)
        if len(parts) == 6 and parts[0].replace("/", "").isdigit():
            where = parts[5]
            try:
                cum, _ = float(parts[3]), float(parts[1])
            except ValueError:  # the header line
                continue
            own = float(parts[1])
            mine = "dynnet/" in where and "<string>" not in where
            if cum < 0.05 or not (mine or own >= 0.03 or "savefig" in where):
                continue
            where = where.replace(str(ROOT) + "/", "")
            where = re.sub(r".*site-packages/", "", where)
            out.append(f"| {cum:.3f} | {float(parts[1]):.3f} | {parts[0]} | `{where}` |")
        if len(out) >= count:
            break
    return out


def cli_table(args) -> str:
    lines = ["", "### `python -m dynnet run paper --out DIR` (subprocess, wall s)", ""]
    with tempfile.TemporaryDirectory() as tmp:
        out = str(Path(tmp) / "out")
        python = [sys.executable]
        commands = {
            "python -c pass (the interpreter)": python + ["-c", "pass"],
            "python -c 'import dynnet.cli'": python + ["-c", "import dynnet.cli"],
            "python -m dynnet --version": python + ["-m", "dynnet", "--version"],
            "python -m dynnet run paper --out DIR --no-figures":
                python + ["-m", "dynnet", "run", "paper", "--out", out, "--no-figures"],
            "python -m dynnet run paper --out DIR": python + ["-m", "dynnet", "run", "paper",
                                                              "--out", out],
        }  # fmt: skip
        lines += ["| command | median s | runs (s) | target |", "|---|---:|---|---|"]
        for label, argv in commands.items():
            times = [_time_command(argv) for _ in range(args.repeat)]
            target = ""
            if label.startswith("python -m dynnet run"):
                target = "<= 3 s: " + ("met" if statistics.median(times) <= 3 else "missed")
            lines.append(f"| `{label}` | {statistics.median(times):.2f} | "
                         f"{', '.join(f'{t:.2f}' for t in times)} | {target} |")  # fmt: skip

        # where the time goes: fresh processes, phases timed where the command calls them
        flags = (("with figures", []), ("--no-figures", ["--no-figures"]))
        runs = {flag: [_phases(out, extra) for _ in range(args.repeat)] for flag, extra in flags}
        keys = ["import dynnet.cli", "load scenario", "build network", "run (solve)",
                "write results (all)", "  state arrays", "  report: surface crossings",
                "  figures", "    figure axes (the first imports matplotlib)", "cli.main total",
                "cli.main outside the phases above"]  # fmt: skip

        def value(data, key):
            phases = data["phases"]
            if key == "import dynnet.cli":
                return data[key]
            if key == "cli.main total":
                return data["cli.main"]
            if key == "cli.main outside the phases above":
                top = sum(v for k, v in phases.items() if not k.startswith(" "))
                return data["cli.main"] - top
            return phases.get(key)

        lines += ["", "where the time of `dynnet.cli.main(['run', 'paper', '--out', DIR])` goes, "
                  f"in fresh processes (s, median of {args.repeat}; indented rows are parts of the "
                  "row above; the interpreter's own start is the `python -c pass` row):", "",
                  "| phase | with figures | --no-figures |", "|---|---:|---:|"]  # fmt: skip
        for key in keys:
            cells = []
            for batch in runs.values():
                values = [value(d, key) for d in batch]
                values = [v for v in values if v is not None]
                cells.append(f"{statistics.median(values):.3f}" if values else "-")
            lines.append(f"| {key} | {cells[0]} | {cells[1]} |")
        profile = _phases(out, [], profile=True)["profile"]
        lines += ["", "largest imports of `python -m dynnet run paper --out DIR --no-figures` "
                  "(-X importtime, cumulative s, where each is first imported; packages and "
                  "dynnet's modules; nested rows overlap):", "",
                  "| cumulative s | module |", "|---:|---|"]  # fmt: skip
        argv = ["-m", "dynnet", "run", "paper", "--out", out, "--no-figures"]
        for t, name in _importtime(argv)[:25]:
            lines.append(f"| {t:.3f} | {name} |")
        lines += ["", "cProfile of `dynnet.cli.main` with figures, one more process (cumulative s, "
                  "own s, calls, function; dynnet's functions >= 0.05 s cumulative, others >= "
                  "0.03 s own; profiling slows it):",
                  "", "| cum s | own s | calls | function |",
                  "|---:|---:|---:|---|", *_profile_lines(profile)]  # fmt: skip
    return "\n".join(lines)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--max-rounds", type=int, default=3000)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--scenes", nargs="+", default=["paper", "rigid"],
                        choices=("paper", "rigid"))  # fmt: skip
    parser.add_argument("--fractions", type=float, nargs="+",
                        default=[1.02, 0.999, 0.99, 0.95, 0.9, 0.8])  # fmt: skip
    parser.add_argument("--one-thread", action="store_true",
                        help="one BLAS thread (OPENBLAS/OMP/MKL_NUM_THREADS=1, also for the "
                        "commands of part 2); default: as the environment has it")  # fmt: skip
    parser.add_argument("--no-steps", action="store_true", help="skip part 1")
    parser.add_argument("--no-cli", action="store_true", help="skip part 2")
    args = parser.parse_args(argv)
    import numpy

    print(
        f"python {platform.python_version()}, numpy {numpy.__version__}, {os.cpu_count()} "
        f"cpus, load {' '.join(f'{x:.1f}' for x in os.getloadavg())}, "
        f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', '(unset)')}",
        flush=True,
    )
    if not args.no_steps:
        print(steps_table(args), flush=True)
    if not args.no_cli:
        print(cli_table(args), flush=True)


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
