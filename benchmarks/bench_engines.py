"""Per-round time of the object engine and the vectorised engine on the paper's scene.

Run ``python benchmarks/bench_engines.py [--rounds-object 3] [--rounds-vectorized 30]``.

The scene is section 3's (``dynnet.meshes.paper_scene()`` + ``assemble()``: 3236 nodes, about
18,500 undirected internal edges from the surface triangles and Delaunay tetrahedra). Both
engines run the same rounds from identical networks, in one process, with the same detector; the
detector is timed separately (it is shared by both engines). The phases are the engine calls a
:class:`dynnet.Scheduler` round makes, timed one by one with the scheduler's own order:

snapshot -> forces -> depths -> transition -> detect -> correct -> commit

"engine" is the sum of the engine's phases (everything but detection); "scheduler step" is a
whole ``Scheduler.step()`` (engine, detection and the scheduler's bookkeeping). Times are medians
over the rounds run; the ratio is object / vectorised.

The detector is a stand-in for the paper's radial ``Cv`` (cheap and deterministic, enough for
timing): a surface vertex of one body that lies inside the *rest* shape of the other (the ball
r = 45, the box of edge 90) corresponds to the nearest surface vertex of the other body, found with
a KD-tree over the current positions.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from dynnet import Correspondences, DynamicNetwork, Scheduler  # noqa: E402
from dynnet.scheduler import correction_weights  # noqa: E402

PHASES = ("snapshot", "forces", "depths", "transition", "correct", "commit")


def paper_network() -> DynamicNetwork:
    """The paper's scene (section 3) as a network: sphere (object 0) and cube (object 1)."""
    from dynnet.meshes import assemble, paper_scene

    scene = assemble(paper_scene())
    return DynamicNetwork.from_arrays(
        scene.rest_positions, scene.object_index, scene.status, scene.internal_edges,
        scene.materials, faces=scene.faces, names=scene.names,
    )  # fmt: skip


class StandInDetector:
    """Inside the other body's rest shape -> the nearest surface vertex of that body (see the
    module docstring). ``positions (n, 3) -> Correspondences``."""

    def __init__(self, network: DynamicNetwork):
        from dynnet.meshes import (
            PAPER_CUBE_CENTRE,
            PAPER_CUBE_EDGE,
            PAPER_SPHERE_CENTRE,
            PAPER_SPHERE_RADIUS,
        )

        topo = network.topology
        self.surface = [np.flatnonzero(topo.surface & (topo.object_index == o)) for o in (0, 1)]
        centre, radius = np.asarray(PAPER_SPHERE_CENTRE, float), float(PAPER_SPHERE_RADIUS)
        low = np.asarray(PAPER_CUBE_CENTRE, float) - PAPER_CUBE_EDGE / 2
        high = low + PAPER_CUBE_EDGE
        self.inside = [  # inside object 0 (the sphere), inside object 1 (the cube)
            lambda x: np.linalg.norm(x - centre, axis=1) < radius,
            lambda x: np.all((x > low) & (x < high), axis=1),
        ]

    def __call__(self, positions, topology) -> Correspondences:
        vertices, targets = [], []
        for own, other in ((0, 1), (1, 0)):
            mine, theirs = self.surface[own], self.surface[other]
            hit = mine[self.inside[other](positions[mine])]
            if hit.size:
                _, nearest = cKDTree(positions[theirs]).query(positions[hit])
                vertices.append(hit)
                targets.append(theirs[nearest])
        if not vertices:
            return Correspondences.empty()
        v, t = np.concatenate(vertices), np.concatenate(targets)
        order = np.argsort(v)
        count = len(v)
        return Correspondences(v[order], np.arange(count + 1), t[order], np.ones(count))


def time_phases(network: DynamicNetwork, engine: str, rounds: int, alpha: float) -> dict:
    """Median seconds of each engine phase and of detection over ``rounds`` rounds."""
    sched = Scheduler(network, StandInDetector(network), alpha=alpha, engine=engine,
                      max_rounds=10**6)  # fmt: skip
    sched.initialise()
    eng = sched.engine
    samples: dict[str, list[float]] = {p: [] for p in (*PHASES, "detect")}
    clock = time.perf_counter
    for r in range(rounds):
        t0 = clock()
        eng.snapshot()
        t1 = clock()
        force, _ = eng.forces()
        t2 = clock()
        eng.depths()
        t3 = clock()
        chi1_prime = eng.transition(force, alpha)
        t4 = clock()
        corr = sched.detect(chi1_prime)
        t5 = clock()
        weights = correction_weights(network, corr, sched.correction)
        chi1 = eng.correct(chi1_prime, corr, weights)
        t6 = clock()
        eng.commit(chi1, corr, r + 1)
        t7 = clock()
        for name, dt in zip((*PHASES[:4], "detect", "correct", "commit"),
                            (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4, t6 - t5, t7 - t6),
                            strict=True):  # fmt: skip
            samples[name].append(dt)
    result = {name: statistics.median(v) for name, v in samples.items()}
    engine_total = [sum(samples[p][i] for p in PHASES) for i in range(rounds)]
    result["engine"] = statistics.median(engine_total)
    result["final"] = eng.positions()
    return result


def time_steps(network: DynamicNetwork, engine: str, rounds: int, alpha: float) -> float:
    """Median seconds of a whole ``Scheduler.step()``."""
    sched = Scheduler(network, StandInDetector(network), alpha=alpha, engine=engine,
                      max_rounds=10**6)  # fmt: skip
    sched.initialise()
    samples = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        sched.step()
        samples.append(time.perf_counter() - t0)
    return statistics.median(samples)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds-object", type=int, default=3)
    parser.add_argument("--rounds-vectorized", type=int, default=30)
    parser.add_argument("--alpha", type=float, default=0.05)
    args = parser.parse_args(argv)

    t0 = time.perf_counter()
    base = paper_network()
    build = time.perf_counter() - t0
    n_edges = len(base.internal_edges)
    print(f"paper scene: {base.n_nodes} nodes, {n_edges} undirected internal edges "
          f"({2 * n_edges} directed), network built in {build:.2f} s")  # fmt: skip

    runs = {"object": args.rounds_object, "vectorized": args.rounds_vectorized}
    phases = {e: time_phases(paper_network(), e, r, args.alpha) for e, r in runs.items()}
    steps = {e: time_steps(paper_network(), e, r, args.alpha) for e, r in runs.items()}

    # same rounds: compare the state after the object engine's rounds
    check = time_phases(paper_network(), "vectorized", args.rounds_object, args.alpha)["final"]
    gap = float(np.abs(check - phases["object"]["final"]).max())

    rows = [*PHASES, "engine", "detect", "scheduler step"]
    print(f"\nper-round time, median over {runs['object']} (object) / "
          f"{runs['vectorized']} (vectorized) rounds, alpha = {args.alpha}\n")  # fmt: skip
    print(f"| {'phase':<16} | {'object ms':>10} | {'vectorized ms':>13} | {'object/vect':>11} |")
    print(f"|{'-' * 18}|{'-' * 11}:|{'-' * 14}:|{'-' * 12}:|")
    for row in rows:
        if row == "scheduler step":
            o, v = steps["object"], steps["vectorized"]
        else:
            o, v = phases["object"][row], phases["vectorized"][row]
        ratio = f"{o / v:.0f}x" if v > 0 else "-"
        label = f"**{row}**" if row == "engine" else row
        print(f"| {label:<16} | {1e3 * o:10.3f} | {1e3 * v:13.3f} | {ratio:>11} |")
    print(f"\nmax |chi1_object - chi1_vectorized| after {runs['object']} rounds: {gap:.3g}")


if __name__ == "__main__":
    main()
