"""Scaling of the vectorised engine: the paper's scene at several resolutions. Not a test.

    python benchmarks/bench_scaling.py [--scales 1 2 4 6.25] [--rounds 20] [--repeat 3]
                                       [--interior proportional|volume|paper|none]

The scene is section 3's (sphere r = 45 pushed 17 % of its diameter into a cube of edge 90, the
same placement, fixed halves and materials as ``dynnet.meshes.paper_scene()``) with the surface
refined by a linear factor ``f``: the sphere gets ``32 f`` segments and ``32 f`` rings, the cube
``16 f`` divisions per edge, so both keep the paper's proportions (f = 1 is the paper's 1026 +
1538 = 2564 vertices; the default scales 1, 2, 4, 6.25 give 2564, 10244, 40964 and 100004 surface
vertices). Interior points (``--interior``):

* ``proportional`` (default): the paper's interior grid with spacing ``11.25 / f^(2/3)``, so the
  interior stays about a quarter of the surface count at every resolution (672 / 2564 at f = 1),
  joined to the surface by the paper's Delaunay-tetrahedra edges;
* ``volume``: spacing ``11.25 / f`` (the interior count grows as ``f^3``: 280,000 points at
  f = 6.25);
* ``paper``: the paper's fixed grid (11.25, 672 points) at every resolution;
* ``none``: surface vertices only, internal edges from the triangles (a membrane; the converging
  mode's auto step is not stable on it, so rounds may end "diverged").

Every resolution runs in a fresh subprocess (so ``ru_maxrss`` is its own peak), builds the
network, runs ``--warmup`` untimed rounds (default 0) and then ``--rounds`` timed rounds of the
default converging mode on the vectorised engine (``dynnet.Scheduler(..., engine="vectorized")``
with eps1 = eps2 = 1e-12, so that no resolution stops early: convergence is not the point), and
times every round's phases exactly where the scheduler calls them (the wrappers of
``bench_engines.py``), in wall time and in CPU time (``time.process_time``). BLAS runs on one
thread in the children (``--threads`` leaves it alone): OpenBLAS otherwise spreads the forces'
matrix products over both cores, and CPU time stops being the work done:

* detect: the collision detector (``SurfacePointDetector``);
* rest: everything else of the round: forces (internal + contact), the transition, the contact
  model's correction and the commit (also listed separately), and the scheduler's own measures.

Resolutions are run in turn ``--repeat`` times (interleaved, so a noisy minute hits all of them);
the tables give medians over repeats of each run's mean per round (``--statistic median``: of
its median round; the detector rebuilds its neighbour lists only in some rounds, so the median
round flips between the two kinds and the mean is the amortised cost).

Memory: ``ru_maxrss`` after the imports, the build (meshes + network), the scheduler (its
eigen-solves) and the rounds, and the tracemalloc peak of 3 extra rounds (what one round
allocates), next to what a dense ``N1 x N2`` float64 array would take: the working set of a round
grows as ``N + edges + contacts``, never as ``N1 N2``.

``--solve METHOD ...`` measures solving instead of rounds (issue 11): every resolution and method
in a fresh subprocess, the network built, then ``dynnet.run`` to the certified result (up to
``--max-rounds``): ``rounds`` (the converging mode's vectorised rounds), ``multilevel``
(``options={"levels": 4}``), ``direct`` (``engine="direct"``); ``--solve-up-to METHOD=F`` skips
a method above resolution F. Per row: rounds (outer iterations for direct), status and
certificate, the solve's wall time, the child's peak RSS, and per method the exponent ``p`` of
``solve time ~ vertices^p`` (least squares over its resolutions; target p <= 1.15) and rounds at
f = 4 over rounds at f = 1 (target <= 1.3).

Ratios: for consecutive resolutions, the vertex ratio, the per-round time ratio and the exponent
``p`` of ``time ~ vertices^p``; "10x vertices costs 10^p x" is checked against the target of
issue 3 (10x the vertices costs <= 15x the time per round, i.e. p <= 1.176), also directly between
the pair whose vertex counts are closest to 10x apart.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PHASES = ("snapshot", "forces", "transition", "correction", "commit", "detect")
TARGET_EXPONENT = math.log(15) / math.log(10)  # 10x vertices <= 15x time
STAT = ["mean"]  # per-round statistic in the tables: "mean" (amortised) or "median"


# --- the child: one resolution ----------------------------------------------------------------


def scene(scale: float, interior: str):
    """The paper's bodies at linear resolution ``scale`` (see the module doc)."""
    import numpy as np

    from dynnet.material import Material
    from dynnet.meshes import (
        PAPER_CUBE_CENTRE,
        PAPER_CUBE_EDGE,
        PAPER_INTERIOR_SPACING,
        PAPER_SPHERE_CENTRE,
        PAPER_SPHERE_RADIUS,
        Body,
        interior_grid,
        subdivided_box,
        uv_sphere,
    )

    n = max(3, round(32 * scale))
    sphere = uv_sphere(PAPER_SPHERE_RADIUS, segments=n, rings=n)
    cube = subdivided_box(PAPER_CUBE_EDGE, divisions=max(1, round(16 * scale)))
    meshes = {"sphere": (sphere, PAPER_SPHERE_CENTRE, 3.0, f"z <= {PAPER_SPHERE_CENTRE[2]}"),
              "cube": (cube, PAPER_CUBE_CENTRE, 1.0, f"z >= {PAPER_CUBE_CENTRE[2]}")}  # fmt: skip
    spacing = {
        "proportional": PAPER_INTERIOR_SPACING / scale ** (2.0 / 3.0),
        "volume": PAPER_INTERIOR_SPACING / scale,
        "paper": PAPER_INTERIOR_SPACING,
        "none": None,
    }[interior]
    bodies = []
    for name, (mesh, centre, k, fixed) in meshes.items():
        points = None
        if spacing is not None:
            placed = mesh.copy()
            placed.apply_translation(centre)
            # the paper's rule: half a spacing off the centre, 0.45 spacing from the surface
            points = interior_grid(placed, spacing, (spacing / 2.0,) * 3, 0.45 * spacing)
        bodies.append(Body(name, mesh, Material(k), fixed=fixed, interior=points,
                           translation=tuple(np.asarray(centre, float)),
                           edge_rule="faces" if spacing is None else "tetrahedra"))  # fmt: skip
    return bodies


def _maxrss_mb() -> float:
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # KiB on Linux


class _Timed:
    """A callable wrapper that adds its wall time to ``clock[key]`` and its CPU time (this
    process, all threads) to ``clock["cpu " + key]``; attributes pass through."""

    def __init__(self, function, clock: dict, key: str):
        self._function, self._clock, self._key = function, clock, key

    def __call__(self, *args, **kwargs):
        start, cpu = time.perf_counter(), time.process_time()
        try:
            return self._function(*args, **kwargs)
        finally:
            self._clock[self._key] += time.perf_counter() - start
            self._clock["cpu " + self._key] += time.process_time() - cpu

    def __getattr__(self, name):
        return getattr(self._function, name)


def child(scale: float, interior: str, rounds: int, warmup: int = 0) -> dict:
    """Build and run one resolution; returns what the table needs (printed as JSON)."""
    from collections import defaultdict

    started = time.perf_counter()
    import numpy as np

    from dynnet import DynamicNetwork, Scheduler
    from dynnet.meshes import assemble

    out: dict = {"scale": scale, "interior": interior, "rss_import_mb": _maxrss_mb(),
                 "import_s": time.perf_counter() - started}  # fmt: skip
    start = time.perf_counter()
    assembly = assemble(scene(scale, interior))
    out["assemble_s"] = time.perf_counter() - start
    start = time.perf_counter()
    net = DynamicNetwork.from_arrays(
        assembly.rest_positions, assembly.object_index, assembly.status, assembly.internal_edges,
        assembly.materials, faces=assembly.faces, names=assembly.names,
    )  # fmt: skip
    out["network_s"] = time.perf_counter() - start
    out["rss_build_mb"] = _maxrss_mb()
    surface = assembly.surface
    counts = np.bincount(assembly.object_index[surface])
    out.update(nodes=int(net.n_nodes), surface=int(surface.sum()),
               surface_per_object=[int(c) for c in counts],
               edges=int(len(net.internal_edges)), faces=int(len(assembly.faces)),
               mean_edge=float(net.mean_edge_length()))  # fmt: skip

    start = time.perf_counter()
    # the default converging mode; termination thresholds out of reach, so every resolution
    # runs the same number of rounds (the rounds themselves do not depend on them)
    sched = Scheduler(net, engine="vectorized", max_rounds=10**6, eps1=1e-12, eps2=1e-12)
    out["scheduler_s"] = time.perf_counter() - start  # includes the spectrum's eigen-solves
    out["rss_scheduler_mb"] = _maxrss_mb()
    clock: dict[str, float] = defaultdict(float)
    engine = sched.engine
    for name in ("snapshot", "forces", "transition", "commit"):
        setattr(engine, name, _Timed(getattr(engine, name), clock, name))
    sched.model.correct = _Timed(sched.model.correct, clock, "correction")
    sched.detector = _Timed(sched.detector, clock, "detect")
    start = time.perf_counter()
    sched.initialise()
    out["initialise_s"] = time.perf_counter() - start
    out["rss_initialise_mb"] = _maxrss_mb()

    start = time.perf_counter()
    for _ in range(warmup):  # untimed rounds first (contacts come back after the first rounds)
        if not sched.step():
            break
    out["warmup_s"] = time.perf_counter() - start
    samples: dict[str, list[float]] = defaultdict(list)
    for _ in range(rounds):
        clock.clear()
        start, cpu = time.perf_counter(), time.process_time()
        going = sched.step()
        step, cpu = time.perf_counter() - start, time.process_time() - cpu
        if not going:  # the final evaluation only (converged, or diverged): not a round
            break
        samples["step"].append(step)
        samples["cpu step"].append(cpu)
        for phase in PHASES:
            samples[phase].append(clock[phase])
            samples["cpu " + phase].append(clock["cpu " + phase])
        samples["rest"].append(step - clock["detect"])
        samples["cpu rest"].append(cpu - clock["cpu detect"])
        samples["contacts"].append(sched.history[-1].contacts)
    out["rounds"] = len(samples["step"])
    out["status"] = sched.status or "running"
    out["rss_rounds_mb"] = _maxrss_mb()
    out["median"] = {key: statistics.median(values) for key, values in samples.items()}
    out["mean"] = {key: statistics.fmean(values) for key, values in samples.items()}
    out["contacts_max"] = int(max(samples["contacts"], default=0))
    out["contacts_median"] = float(statistics.median(samples["contacts"] or [0]))
    out["contacts_initial"] = int(sched.history[0].contacts)
    out["penetration"] = sched.history[-1].max_penetration

    import tracemalloc  # after the timed rounds: it slows every allocation

    tracemalloc.start()
    tracemalloc.reset_peak()
    base, _ = tracemalloc.get_traced_memory()
    for _ in range(3):
        if not sched.step():
            break
    out["round_peak_mb"] = (tracemalloc.get_traced_memory()[1] - base) / 2**20
    tracemalloc.stop()
    n1, n2 = out["surface_per_object"]
    out["dense_n1n2_mb"] = n1 * n2 * 8 / 2**20
    return out


# --- the parent: run, collect, print -------------------------------------------------------------


THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


SOLVERS = {
    "rounds": ("vectorized", None),
    "multilevel": ("vectorized", {"levels": 4}),
    "direct": ("direct", None),
}


def solve_child(scale: float, method: str, max_rounds: int) -> dict:
    """One resolution solved by one method (in its own process: the peak RSS is its own)."""
    import dynnet
    from dynnet import DynamicNetwork

    started = time.perf_counter()
    net = DynamicNetwork.from_meshes(scene(scale, "proportional"))
    build = time.perf_counter() - started
    engine, options = SOLVERS[method]
    started = time.perf_counter()
    result = dynnet.run(net, engine=engine, options=options, max_rounds=max_rounds)
    return {
        "scale": scale, "method": method, "nodes": net.n_nodes,
        "surface": int(net.topology.surface.sum()), "build_s": build,
        "solve_s": time.perf_counter() - started, "rounds": result.rounds,
        "status": result.status, "certified": bool(result.certificate.passed),
        "maxrss_mb": _maxrss_mb(),
    }  # fmt: skip


def solve_report(rows: list[dict]) -> str:
    lines = [
        "| f | surface vertices | nodes | method | status | certified | rounds | solve s | "
        "build s | peak RSS MB |",
        "|---:|---:|---:|---|---|---|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r['scale']:g} | {r['surface']:,} | {r['nodes']:,} | {r['method']} | "
            f"{r['status']} | {'yes' if r['certified'] else 'NO'} | {r['rounds']} | "
            f"{r['solve_s']:.2f} | {r['build_s']:.1f} | {r['maxrss_mb']:.0f} |"
        )
    lines += ["", "| method | resolutions | p (solve s ~ vertices^p, fitted) | rounds at f = 4 / "
              "f = 1 |", "|---|---|---:|---:|"]  # fmt: skip
    for method in dict.fromkeys(r["method"] for r in rows):
        mine = [r for r in rows if r["method"] == method]
        x = [math.log(r["surface"]) for r in mine]
        y = [math.log(r["solve_s"]) for r in mine]
        p = statistics.linear_regression(x, y).slope if len(mine) > 1 else float("nan")
        by_scale = {r["scale"]: r["rounds"] for r in mine}
        ratio = by_scale[4.0] / by_scale[1.0] if {1.0, 4.0} <= by_scale.keys() else float("nan")
        scales = ", ".join(f"{r['scale']:g}" for r in mine)
        lines.append(f"| {method} | {scales} | {p:.2f} | {ratio:.2f} |")
    return "\n".join(lines)


def run_child(scale: float, interior: str, rounds: int, warmup: int = 0,
              threads: bool = False) -> dict:  # fmt: skip
    env = dict(os.environ)
    if not threads:  # one BLAS thread: CPU time = the work, whatever else runs on the machine
        env.update({name: "1" for name in THREAD_VARIABLES})
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")]))
    proc = subprocess.run(
        [sys.executable, __file__, "--child", str(scale), "--interior", interior,
         "--rounds", str(rounds), "--warmup", str(warmup)],
        capture_output=True, text=True, env=env, check=False,
    )  # fmt: skip
    if proc.returncode != 0:
        raise SystemExit(f"scale {scale}: the child failed ({proc.returncode}):\n{proc.stderr}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _median(runs: list[dict], *path) -> float:
    values = []
    for r in runs:
        value = r
        for key in path:
            value = value[key]
        values.append(value)
    return statistics.median(values)


def _time_table(results, scales, first, clock: str) -> list[str]:
    c = "" if clock == "wall" else "cpu "
    lines = [
        "| f | nodes | surface vertices (sphere + cube) | internal edges | contacts at P / max / "
        "median | rounds | status | detect ms | rest ms | round ms | detect % | forces ms | "
        "transition ms | correction ms | commit ms |",
        "|" + "---:|" * 15,
    ]
    for s in scales:
        r, runs = first[s], results[s]
        med = {
            k: _median(runs, STAT[0], c + k)
            for k in ("detect", "rest", "step", "forces", "transition", "correction", "commit")
        }
        lines.append(
            f"| {s:g} | {r['nodes']:,} | {r['surface']:,} ({r['surface_per_object'][0]:,} + "
            f"{r['surface_per_object'][1]:,}) | {r['edges']:,} | {r['contacts_initial']:,} / "
            f"{r['contacts_max']:,} / {r['contacts_median']:,.0f} | "
            f"{r['rounds']} | {r['status']} | {1e3 * med['detect']:.1f} | "
            f"{1e3 * med['rest']:.1f} | {1e3 * med['step']:.1f} | "
            f"{100 * med['detect'] / med['step']:.0f} % | {1e3 * med['forces']:.1f} | "
            f"{1e3 * med['transition']:.1f} | {1e3 * med['correction']:.1f} | "
            f"{1e3 * med['commit']:.1f} |"
        )
    return lines


def _ratio_lines(results, scales, first, clock: str) -> list[str]:
    c = "" if clock == "wall" else "cpu "

    def row(a, b):
        va, vb = first[a]["surface"], first[b]["surface"]
        out = []
        for key in ("step", "detect", "rest"):
            ta, tb = (_median(results[x], STAT[0], c + key) for x in (a, b))
            out.append((tb / ta, math.log(tb / ta) / math.log(vb / va)))
        return va, vb, out

    lines = [
        f"| from f | to f | vertices ratio | round {clock} time ratio | p (round) | 10x costs | "
        "p (detect) | p (rest) | target |",
        "|" + "---:|" * 9,
    ]
    for a, b in zip(scales, scales[1:], strict=False):
        va, vb, ((tr, p), (_, pd), (_, pr)) = row(a, b)
        lines.append(
            f"| {a:g} | {b:g} | {vb / va:.2f} | {tr:.2f} | {p:.3f} | {10**p:.1f}x | {pd:.3f} | "
            f"{pr:.3f} | {'met' if p <= TARGET_EXPONENT else 'missed'} |"
        )
    if len(scales) >= 2:
        pairs = [(a, b) for i, a in enumerate(scales) for b in scales[i + 1 :]]
        a, b = min(
            pairs,
            key=lambda ab: abs(
                math.log(first[ab[1]]["surface"] / first[ab[0]]["surface"]) - math.log(10)
            ),
        )
        va, vb, ((tr, p), _, _) = row(a, b)
        lo, hi = scales[0], scales[-1]
        _, _, ((_, p_all), _, _) = row(lo, hi)
        lines += [
            "",
            f"{clock}: closest to 10x: f {a:g} -> {b:g}: {vb / va:.2f}x the vertices cost "
            f"{tr:.2f}x the time per round (p = {p:.3f}: 10x costs {10**p:.1f}x): target <= 15x "
            f"{'met' if 10**p <= 15 else 'missed'}; overall f {lo:g} -> {hi:g}: p = {p_all:.3f} "
            f"(10x costs {10**p_all:.1f}x)",
        ]
    return lines


def report(results: dict[float, list[dict]], args) -> str:
    scales = sorted(results)
    first = {s: results[s][0] for s in scales}
    lines = [
        f"vectorised engine, mode 'converging' (defaults), {args.rounds} rounds per resolution "
        f"after {args.warmup} untimed, interior {args.interior!r}; medians over {args.repeat} "
        f"run(s) of the per-round {STAT[0]}s",
        "",
        "wall time per round:",
        "",
        *_time_table(results, scales, first, "wall"),
        "",
        "CPU time per round (process_time, all threads of the process: with one BLAS thread, "
        "the work itself, whatever else runs on the machine; wall < CPU means a second "
        "thread, wall > CPU waiting for a core):",
        "",
        *_time_table(results, scales, first, "cpu"),
        "",
        "set-up (wall s): build = meshes + interior points + tetrahedra + network; scheduler = "
        "Scheduler() (the spectrum's eigen-solves) + initialise (the first detection, at P)",
        "",
        "| f | assemble | network | build | scheduler | initialise |",
        "|" + "---:|" * 6,
    ]
    for s in scales:
        runs = results[s]
        a, n = _median(runs, "assemble_s"), _median(runs, "network_s")
        lines.append(
            f"| {s:g} | {a:.2f} | {n:.2f} | {a + n:.2f} | "
            f"{_median(runs, 'scheduler_s'):.2f} | {_median(runs, 'initialise_s'):.2f} |"
        )
    lines += [
        "",
        "memory (MB; maxrss is the process's peak so far, round peak = tracemalloc peak of 3 "
        "rounds; dense N1 x N2 = a float64 array over every (sphere, cube) vertex pair):",
        "",
        "| f | maxrss after import | after build | after scheduler + initialise | after rounds | "
        "round peak | round peak per 1000 (N + edges + contacts) | build per 1000 (N + edges) | "
        "dense N1 x N2 |",
        "|" + "---:|" * 9,
    ]
    for s in scales:
        r, runs = first[s], results[s]
        size = r["nodes"] + r["edges"] + r["contacts_max"]
        peak = _median(runs, "round_peak_mb")
        build = _median(runs, "rss_build_mb") - _median(runs, "rss_import_mb")
        lines.append(
            f"| {s:g} | {_median(runs, 'rss_import_mb'):.0f} | {_median(runs, 'rss_build_mb'):.0f}"
            f" | {_median(runs, 'rss_initialise_mb'):.0f} | {_median(runs, 'rss_rounds_mb'):.0f} | "
            f"{peak:.1f} | {1e3 * peak / size:.3f} | "
            f"{1e3 * build / (r['nodes'] + r['edges']):.3f} | {r['dense_n1n2_mb']:,.0f} |"
        )
    for clock in ("wall", "cpu"):
        lines += [
            "",
            f"ratios, {clock} time (time per round ~ vertices^p; the target 10x vertices <= 15x "
            f"time is p <= {TARGET_EXPONENT:.3f}):",
            "",
            *_ratio_lines(results, scales, first, clock),
        ]
    return "\n".join(lines)


def solve_main(args) -> None:
    from importlib.metadata import version

    libraries = ", ".join(f"{name} {version(name)}" for name in ("numpy", "scipy", "cholespy"))
    print(f"{platform.node()} {platform.machine()}, {os.cpu_count()} cpus, load "
          f"{' '.join(f'{x:.1f}' for x in os.getloadavg())}; python "
          f"{platform.python_version()}, {libraries}; BLAS threads 1", flush=True)  # fmt: skip
    limits = {k: float(v) for k, v in (item.split("=") for item in args.solve_up_to)}
    env = dict(os.environ)
    env.update({name: "1" for name in THREAD_VARIABLES})
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")]))
    rows = []
    for scale in args.scales:
        for method in args.solve:
            if scale > limits.get(method, math.inf):
                continue
            proc = subprocess.run(
                [sys.executable, __file__, "--child", str(scale), "--child-method", method,
                 "--max-rounds", str(args.max_rounds)],
                capture_output=True, text=True, env=env, check=False,
            )  # fmt: skip
            if proc.returncode != 0:
                raise SystemExit(f"f={scale} {method}: the child failed:\n{proc.stderr}")
            rows.append(json.loads(proc.stdout.strip().splitlines()[-1]))
            r = rows[-1]
            print(f"  f={scale:g} {method}: {r['status']} {r['rounds']} in {r['solve_s']:.1f} s, "
                  f"{r['maxrss_mb']:.0f} MB", file=sys.stderr, flush=True)  # fmt: skip
    print(solve_report(rows))


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scales", type=float, nargs="+", default=[1.0, 2.0, 4.0, 6.25])
    parser.add_argument("--rounds", type=int, default=20)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--warmup", type=int, default=0,
                        help="untimed rounds before the timed ones (default 0)")  # fmt: skip
    parser.add_argument("--interior", default="proportional",
                        choices=("proportional", "volume", "paper", "none"))  # fmt: skip
    parser.add_argument("--statistic", default="mean", choices=("mean", "median"),
                        help="per-round statistic of a run: mean (amortised: the detector "
                        "rebuilds its neighbour lists only some rounds) or median")  # fmt: skip
    parser.add_argument(
        "--threads",
        action="store_true",
        help="leave BLAS threading alone (default: one thread per child)",
    )
    parser.add_argument(
        "--solve",
        nargs="+",
        choices=list(SOLVERS),
        default=None,
        help="solve to the certified result with these methods (issue 11)",
    )
    parser.add_argument(
        "--solve-up-to",
        nargs="+",
        default=[],
        metavar="METHOD=F",
        help="skip METHOD above resolution F",
    )
    parser.add_argument("--max-rounds", type=int, default=1500)
    parser.add_argument("--child", type=float, help=argparse.SUPPRESS)
    parser.add_argument("--child-method", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    STAT[0] = args.statistic
    if args.child is not None and args.child_method is not None:
        print(json.dumps(solve_child(args.child, args.child_method, args.max_rounds)))
        return
    if args.child is not None:
        print(json.dumps(child(args.child, args.interior, args.rounds, args.warmup)))
        return
    if args.solve:
        solve_main(args)
        return

    blas = "default" if args.threads else "1 (OPENBLAS/OMP/MKL_NUM_THREADS=1)"
    print(f"python {platform.python_version()}, {platform.machine()}, {os.cpu_count()} cpus, "
          f"load {' '.join(f'{x:.1f}' for x in os.getloadavg())}, BLAS threads {blas}",
          flush=True)  # fmt: skip
    results: dict[float, list[dict]] = {s: [] for s in args.scales}
    started = time.perf_counter()
    for repeat in range(args.repeat):
        for s in args.scales:
            r = run_child(s, args.interior, args.rounds, args.warmup, args.threads)
            results[s].append(r)
            print(
                f"  run {repeat + 1}/{args.repeat} f={s:g}: {r['surface']:,} vertices, "
                f"{r['nodes']:,} nodes, {1e3 * r['mean']['step']:.1f} ms/round (mean; cpu "
                f"{1e3 * r['mean']['cpu step']:.1f}) "
                f"({r['rounds']} rounds, {r['status']}), build "
                f"{r['assemble_s'] + r['network_s']:.1f} s, "
                f"{time.perf_counter() - started:.0f} s so far",
                file=sys.stderr,
                flush=True,
            )
    print(report(results, args))


if __name__ == "__main__":
    main()
