"""The direct solver against the converging mode's rounds and the ARAP baseline, by resolution.

    python benchmarks/bench_direct.py [--scales 1 2 4] [--repeat 3] [--margin 0.05]
                                      [--max-rounds 5000] [--rounds-up-to F] [--threads]
    python benchmarks/bench_direct.py --auto [--repeat 5] [--margin 0.05]

The scenes are ``bench_scaling.py``'s: the paper's (section 3; f = 1 is
``dynnet.scenarios.load_scenario("paper").network()``, 2564 surface vertices) refined by a linear
factor f (f = 2, 4, 6.25: 10244, 40964, 100004 surface vertices), interior points in proportion.
Every resolution runs in its own subprocess (so the peak memory is its own); in it, ``--repeat``
times in turn (interleaved, so a noisy minute hits every solver):

* ``direct``: ``dynnet.solve.direct.solve_equilibrium`` (what ``engine="auto"`` runs on these
  scenes);
* ``rounds``: ``dynnet.run(engine="vectorized")``, the converging mode's rounds (up to
  ``--max-rounds``; only up to f = ``--rounds-up-to``, they are slow);
* ``ARAP``: ``bench_arap.py``'s baseline (surface mesh, up to 3 passes, gap 0.04 L, its
  ``--gaps 0.25`` on the paper scene: the variant that leaves nothing inside), detection
  included.

Both dynnet solvers run with ``options={"margin": M}`` (``--margin``, default 0.05 L): with the
default margin 0 the surfaces end touching and the certificate finds edges crossing by rounding
(status "uncertified"). Wall times include everything from the built network to the certified
result (factorisations, detections, the certificate, writing the nodes). Printed per row: the
median wall time, outer iterations (direct) or rounds, status and certificate, the deepest
penetration and largest mobile force left (against eps2), the distance between the direct and
the rounds' results, and the process's peak memory; then the time ratios and the exponent ``p``
of ``time ~ (surface vertices)^p``, pairwise and fitted over all resolutions (least squares in
log-log), against the target p <= 1.15.

``--auto`` times the direct solver and the rounds on the built-in scenarios instead, next to
what ``engine="auto"`` picks for them (:func:`dynnet.solve.direct.choose_engine`): the measurements
behind :data:`dynnet.solve.direct.AUTO_DIRECT_NODES`.

By default BLAS runs single-threaded (``OPENBLAS_NUM_THREADS=1`` etc., set before numpy loads):
on a shared 2-core machine multi-threaded OpenBLAS stalled a 260 x 260 Cholesky for up to 0.3 s.
``--threads`` leaves it alone.
"""

from __future__ import annotations

import os
import sys

if "--threads" not in sys.argv:
    for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(_name, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import time  # noqa: E402
from importlib.metadata import version  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
TARGET_EXPONENT = 1.15
#: the ARAP baseline's gap in mean edge lengths (bench_arap.py's --gaps 0.25 on the paper scene)
ARAP_GAP = 0.25 / 6.17
#: a run longer than this is not repeated
LONG_RUN_S = 30.0


def _maxrss_mb() -> float:
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _pressed(net) -> set[int]:
    return {n.id for n in net.nodes if n.contact is not None and n.contact.force > 0}


def _row(result, walls, net) -> dict:
    return {
        "walls": walls,
        "status": result.status,
        "iterations": result.rounds,
        "certified": bool(result.certificate is not None and result.certificate.passed),
        "max_penetration": result.max_penetration,
        "max_force": result.max_residual_force,
        "eps2": result.eps2,
        "pressed": len(_pressed(net)),
        "solver": result.settings.get("solver", {}),
    }


def child(scale: float, repeat: int, margin: float, max_rounds: int, rounds: bool) -> dict:
    """One resolution: direct, rounds and ARAP, ``repeat`` times in turn."""
    from bench_arap import ArapBaseline, penetration
    from bench_scaling import scene

    import dynnet
    from dynnet import DynamicNetwork
    from dynnet.meshes import assemble
    from dynnet.solve.direct import solve_equilibrium

    bodies = scene(scale, "proportional")
    net = DynamicNetwork.from_meshes(bodies)
    options = {"margin": margin}
    solvers = {
        "direct": lambda: solve_equilibrium(net, options=options),
        "rounds": lambda: dynnet.run(
            net, engine="vectorized", options=options, max_rounds=max_rounds
        ),
    }
    if not rounds:
        del solvers["rounds"]
    assembly = assemble(bodies)
    baseline = ArapBaseline(assembly, "surface", ARAP_GAP * net.mean_edge_length(), 3)
    walls = {name: [] for name in [*solvers, "ARAP"]}
    results, positions = {}, {}
    for attempt in range(repeat):
        for name, solve in solvers.items():
            if attempt and walls[name][0] > LONG_RUN_S:
                continue
            started = time.perf_counter()
            results[name] = solve()
            walls[name].append(time.perf_counter() - started)
            positions[name] = net.positions()
            results[name] = _row(results[name], walls[name], net)
        if attempt and walls["ARAP"][0] > LONG_RUN_S:
            continue
        started = time.perf_counter()
        x = baseline()
        walls["ARAP"].append(time.perf_counter() - started)
    deepest, inside = penetration(assembly, x)
    results["ARAP"] = {"walls": walls["ARAP"], "iterations": baseline.used,
                       "max_penetration": deepest, "inside": inside}  # fmt: skip
    out = {
        "scale": scale,
        "nodes": net.n_nodes,
        "surface": int(np.count_nonzero(net.topology.surface)),
        "length": net.mean_edge_length(),
        "results": results,
        "maxrss_mb": _maxrss_mb(),
    }
    if "rounds" in positions:
        gap = np.linalg.norm(positions["rounds"] - positions["direct"], axis=1)
        out["distance"] = {"max": float(gap.max()), "mean": float(gap.mean())}
    return out


def _run_child(scale, args) -> dict:
    command = [sys.executable, str(Path(__file__).resolve()), "--child", str(scale),
               "--repeat", str(args.repeat), "--margin", str(args.margin),
               "--max-rounds", str(args.max_rounds),
               "--rounds-up-to", str(args.rounds_up_to)]  # fmt: skip
    if args.threads:
        command.append("--threads")
    done = subprocess.run(command, check=True, capture_output=True, text=True)  # fmt: skip
    return json.loads(done.stdout.strip().splitlines()[-1])


def _fit(points: list[tuple[float, float]]) -> float:
    """The least-squares slope of log(time) against log(vertices)."""
    x = np.log([p[0] for p in points])
    y = np.log([p[1] for p in points])
    return float(np.polyfit(x, y, 1)[0])


def _versions() -> str:
    names = ("numpy", "scipy", "cholespy", "libigl", "networkx")
    return ", ".join(f"{name} {version(name)}" for name in names)


def _ratio(wall: dict, a: str, b: str) -> str:
    return f"{wall[a] / wall[b]:.2f}" if a in wall and b in wall else "-"


def report(runs: list[dict], args) -> str:
    blas = "default" if args.threads else "1"
    lines = [
        f"python {platform.python_version()}, {platform.machine()}, {os.cpu_count()} cpus, "
        f"load {' '.join(f'{x:.1f}' for x in os.getloadavg())}, BLAS threads {blas}; "
        f"dynnet {version('dynnet')}, {_versions()}",
        f"options margin {args.margin:g} L; wall = median of up to {args.repeat} runs (runs "
        f"over {LONG_RUN_S:g} s not repeated)",
        "",
        "| f | nodes | surface vertices | solver | wall s | iterations | status | certified | "
        "max pen / L | max force / eps2 | pressed | peak MB |",
        "|" + "---:|" * 3 + "---|" + "---:|" * 2 + "---|---|" + "---:|" * 4,
    ]
    times: dict[str, list[tuple[float, float]]] = {}
    for r in runs:
        for name, row in r["results"].items():
            wall = statistics.median(row["walls"])
            times.setdefault(name, []).append((r["surface"], wall))
            force = row.get("max_force")
            force = "-" if force is None else f"{force / row['eps2']:.2f}"
            lines.append(
                f"| {r['scale']:g} | {r['nodes']:,} | {r['surface']:,} | {name} | {wall:.3f} | "
                f"{row['iterations']} | {row.get('status', '-')} | "
                f"{'yes' if row.get('certified') else '-' if 'certified' not in row else 'NO'} | "
                f"{row['max_penetration'] / r['length']:.2%} | "
                f"{force} | "
                f"{row.get('pressed', '-')} | {r['maxrss_mb']:.0f} |"
            )
    lines += ["", "| f | direct / rounds | direct / ARAP | rounds / ARAP | rounds - direct: "
              "max / L, mean / L | direct inner steps | direct factor s | ARAP solves |",
              "|" + "---:|" * 8]  # fmt: skip
    for r in runs:
        wall = {name: statistics.median(row["walls"]) for name, row in r["results"].items()}
        distance = r.get("distance")
        gap = "-" if distance is None else (f"{distance['max'] / r['length']:.2%}, "
                                            f"{distance['mean'] / r['length']:.3%}")  # fmt: skip
        solver = r["results"]["direct"]["solver"]
        lines.append(
            f"| {r['scale']:g} | {_ratio(wall, 'direct', 'rounds')} | "
            f"{_ratio(wall, 'direct', 'ARAP')} | {_ratio(wall, 'rounds', 'ARAP')} | {gap} | "
            f"{sum(solver['inner_steps'])} | "
            f"{solver['factor_seconds']:.2f} | {r['results']['ARAP']['iterations']} |"
        )
    lines += ["", f"time ~ (surface vertices)^p (target p <= {TARGET_EXPONENT}):", "",
              "| solver | pairwise p | fitted p (all resolutions) | target |",
              "|---|---|---:|---|"]  # fmt: skip
    for name, points in times.items():
        if len(points) < 2:
            continue
        pairs = ", ".join(
            f"{math.log(tb / ta) / math.log(vb / va):.2f}"
            for (va, ta), (vb, tb) in zip(points, points[1:], strict=False)
        )
        p = _fit(points)
        lines.append(f"| {name} | {pairs} | {p:.2f} | "
                     f"{'met' if p <= TARGET_EXPONENT else 'missed'} |")  # fmt: skip
    return "\n".join(lines)


def auto_table(args) -> str:
    """Direct and rounds on the built-in scenarios, side by side, and what auto picks."""
    import dynnet
    from dynnet.scenarios import builtin_scenarios, load_scenario
    from dynnet.solve.direct import choose_engine

    options = {"margin": args.margin}
    lines = [
        f"python {platform.python_version()}, {os.cpu_count()} cpus, dynnet "
        f"{version('dynnet')}; margin {args.margin:g} L, median of {args.repeat}",
        "",
        "| scenario | nodes | direct s | rounds s | direct / rounds | direct | rounds | "
        "auto picks |",
        "|---|---:|---:|---:|---:|---|---|---|",
    ]
    for name in builtin_scenarios():
        scenario = load_scenario(name)
        network = scenario.network()
        detector = scenario.detector("converging")
        choice = choose_engine(network, detector, options=options)
        walls, shown = {"direct": [], "vectorized": []}, {}
        for _ in range(args.repeat):
            for engine in walls:
                started = time.perf_counter()
                try:
                    result = dynnet.run(network, scenario.detector("converging"), engine=engine,
                                        options=options)  # fmt: skip
                except dynnet.errors.InputError as error:
                    shown[engine] = f"refused: {str(error)[:40]}..."
                    continue
                walls[engine].append(time.perf_counter() - started)
                shown[engine] = f"{result.status}, {result.rounds}"
        wall = {k: statistics.median(v) if v else math.nan for k, v in walls.items()}
        lines.append(
            f"| {name} | {network.n_nodes:,} | {wall['direct']:.3f} | {wall['vectorized']:.3f} | "
            f"{wall['direct'] / wall['vectorized']:.2f} | {shown['direct']} | "
            f"{shown['vectorized']} | {choice.engine} ({choice.reason}) |"
        )
    return "\n".join(lines)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scales", type=float, nargs="+", default=[1.0, 2.0, 4.0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--margin", type=float, default=0.05, help="options margin (in L)")
    parser.add_argument("--max-rounds", type=int, default=5000)
    parser.add_argument("--rounds-up-to", type=float, default=4.0,
                        help="run the rounds only up to this f (default 4)")  # fmt: skip
    parser.add_argument("--auto", action="store_true",
                        help="the built-in scenarios: direct, rounds and auto's pick")  # fmt: skip
    parser.add_argument("--threads", action="store_true", help="leave BLAS threading alone")
    parser.add_argument("--child", type=float, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child is not None:
        result = child(args.child, args.repeat, args.margin, args.max_rounds,
                       args.child <= args.rounds_up_to)  # fmt: skip
        print(json.dumps(result))
        return
    if args.auto:
        print(auto_table(args))
        return
    runs = []
    started = time.perf_counter()
    for scale in args.scales:
        runs.append(_run_child(scale, args))
        walls = {k: f"{statistics.median(v['walls']):.2f}" for k, v in runs[-1]["results"].items()}
        print(f"  f={scale:g}: {walls} s, {time.perf_counter() - started:.0f} s so far",
              file=sys.stderr, flush=True)  # fmt: skip
    print(report(runs, args))


if __name__ == "__main__":
    main()
