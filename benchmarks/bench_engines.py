"""Per-round time of the object engine and the vectorised engine on the paper's scene.

Run ``python benchmarks/bench_engines.py [--rounds-object 3] [--rounds-vectorized 30]``.

The scene is section 3's (``dynnet.meshes.paper_scene()`` + ``assemble()``: 3236 nodes, about
18,500 undirected internal edges from the surface triangles and Delaunay tetrahedra). Both
engines run the same rounds from identical networks, in one process, with the same detector.

Each round is a real ``Scheduler.step()``; the engine's methods, the contact model's correction
and the detector are wrapped with timers, so every phase is timed exactly where and as the
scheduler calls it:

* snapshot, forces (internal + external signals), transition: the engine;
* correction: the contact model's correction step, including the engine call it makes
  (``move_toward`` for the paper, ``push`` for the converging mode); commit: the engine;
* detect: the collision detector (shared by both engines, not part of the engine's work);
* engine = snapshot + forces + transition + correction + commit; step = the whole round.

Times are medians over the rounds run; the ratio is object / vectorised. A table is printed per
mode: "paper" (the paper's contact with the radial detector of section 3) and "converging"
(contact forces and surface points, its default detector), both with alpha = 0.05 (below the
scene's stability limit; the converging mode's own step comes from an eigen-solve).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from dynnet import DynamicNetwork, Scheduler  # noqa: E402

ENGINE_PHASES = ("snapshot", "forces", "transition", "correction", "commit")
ROWS = (*ENGINE_PHASES, "engine", "detect", "step")


def paper_network() -> DynamicNetwork:
    """The paper's scene (section 3) as a network: sphere (object 0) and cube (object 1)."""
    from dynnet.meshes import assemble, paper_scene

    scene = assemble(paper_scene())
    return DynamicNetwork.from_arrays(
        scene.rest_positions, scene.object_index, scene.status, scene.internal_edges,
        scene.materials, faces=scene.faces, names=scene.names,
    )  # fmt: skip


def paper_detector():
    """Section 3's detector: radial correspondence from the sphere's centre."""
    from dynnet.collision.detectors import RadialDetector
    from dynnet.meshes import PAPER_SPHERE_CENTRE

    return RadialDetector(PAPER_SPHERE_CENTRE)


class _Timed:
    """A callable wrapper that adds its wall time to ``clock[key]`` (attributes pass through)."""

    def __init__(self, function, clock: dict, key: str):
        self._function, self._clock, self._key = function, clock, key

    def __call__(self, *args, **kwargs):
        start = time.perf_counter()
        try:
            return self._function(*args, **kwargs)
        finally:
            self._clock[self._key] += time.perf_counter() - start

    def __getattr__(self, name):
        return getattr(self._function, name)


def make_scheduler(network: DynamicNetwork, mode: str, engine: str, alpha: float) -> Scheduler:
    common = dict(alpha=alpha, engine=engine, max_rounds=10**6)
    if mode == "paper":
        return Scheduler(network, paper_detector(), mode="paper", **common)
    return Scheduler(network, mode="converging", **common)


def time_rounds(mode: str, engine: str, rounds: int, alpha: float) -> dict:
    """Median seconds per round of every phase, and the final positions."""
    sched = make_scheduler(paper_network(), mode, engine, alpha)
    clock: dict[str, float] = defaultdict(float)
    eng = sched.engine
    for name in ("snapshot", "forces", "transition", "commit"):
        setattr(eng, name, _Timed(getattr(eng, name), clock, name))
    sched.model.correct = _Timed(sched.model.correct, clock, "correction")
    sched.detector = _Timed(sched.detector, clock, "detect")
    sched.initialise()
    samples = defaultdict(list)
    for _ in range(rounds):
        clock.clear()
        start = time.perf_counter()
        going = sched.step()
        clock["step"] = time.perf_counter() - start
        clock["engine"] = sum(clock[p] for p in ENGINE_PHASES)
        for row in ROWS:
            samples[row].append(clock[row])
        if not going:
            break
    result = {row: statistics.median(samples[row]) for row in ROWS}
    result["rounds"] = len(samples["step"])
    result["final"] = eng.positions()
    return result


def table(mode: str, times: dict, gap: float, compared: int) -> str:
    o, v = times["object"], times["vectorized"]
    lines = [
        f"mode {mode!r}: median over {o['rounds']} (object) / {v['rounds']} (vectorized) rounds",
        "",
        f"| {'phase':<12} | {'object ms':>10} | {'vectorized ms':>13} | {'object/vect':>11} |",
        f"|{'-' * 14}|{'-' * 11}:|{'-' * 14}:|{'-' * 12}:|",
    ]
    for row in ROWS:
        a, b = o[row], v[row]
        ratio = f"{a / b:.0f}x" if b > 0 else "-"
        label = f"**{row}**" if row in ("engine", "step") else row
        lines.append(f"| {label:<12} | {1e3 * a:10.3f} | {1e3 * b:13.3f} | {ratio:>11} |")
    lines.append("")
    lines.append(f"max |chi1_object - chi1_vectorized| after {compared} rounds: {gap:.3g}")
    return "\n".join(lines)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds-object", type=int, default=3)
    parser.add_argument("--rounds-vectorized", type=int, default=30)
    parser.add_argument("--alpha", type=float, default=0.05)
    parser.add_argument("--modes", nargs="+", default=["paper", "converging"])
    args = parser.parse_args(argv)

    start = time.perf_counter()
    base = paper_network()
    build = time.perf_counter() - start
    m = len(base.internal_edges)
    print(f"paper scene: {base.n_nodes} nodes, {m} undirected internal edges ({2 * m} directed), "
          f"network built in {build:.2f} s\n")  # fmt: skip
    rounds = {"object": args.rounds_object, "vectorized": args.rounds_vectorized}
    for mode in args.modes:
        times = {e: time_rounds(mode, e, r, args.alpha) for e, r in rounds.items()}
        # the same rounds: the vectorised engine's state after as many rounds as the object's
        n = times["object"]["rounds"]
        check = time_rounds(mode, "vectorized", n, args.alpha)["final"]
        gap = float(np.abs(check - times["object"]["final"]).max())
        print(table(mode, times, gap, n))
        print()


if __name__ == "__main__":
    main()
