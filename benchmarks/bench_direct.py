"""The direct equilibrium solver on the paper's scene, against the converging mode's rounds.

    python benchmarks/bench_direct.py [--engine vectorized|object] [--max-rounds N] [--threads]

For the paper's scene (``dynnet.meshes.paper_scene()``) and its rigid-sphere variant (Figure 7),
prints per solver: outer iterations (or rounds), wall time, the final max penetration and max
mobile force, and the distance between the direct solution and the rounds' result (max and mean
over nodes, absolute and in mean edge lengths L).

By default BLAS runs single-threaded (``OPENBLAS_NUM_THREADS=1`` etc., set before numpy loads):
on a shared 2-core machine multi-threaded OpenBLAS stalled a 260 x 260 Cholesky for up to 0.3 s
(median 1 ms) and made the Schur method ~15x slower. ``--threads`` keeps the default.
"""

from __future__ import annotations

import os
import sys

if "--threads" not in sys.argv:
    for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(_name, "1")

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

import dynnet  # noqa: E402
from dynnet import DynamicNetwork  # noqa: E402
from dynnet.direct import solve_equilibrium  # noqa: E402
from dynnet.meshes import paper_scene  # noqa: E402


def pressed(net) -> set[int]:
    return {n.id for n in net.nodes if n.contact is not None and n.contact.force > 0}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--engine", default="vectorized", choices=("vectorized", "object"))
    parser.add_argument("--max-rounds", type=int, default=None,
                        help="rounds limit (default 1000 vectorized, 300 object)")  # fmt: skip
    parser.add_argument("--threads", action="store_true", help="leave BLAS threading alone")
    args = parser.parse_args(argv)
    max_rounds = args.max_rounds or (1000 if args.engine == "vectorized" else 300)

    header = ("| scene | solver | iterations | wall s | max pen | max mobile force | eps2 | "
              "pressed | dist max | dist mean | max / L | mean / L |")  # fmt: skip
    lines = [header, "|" + "---|" * (header.count("|") - 1)]
    for rigid in (False, True):
        scene = "rigid sphere" if rigid else "paper"
        net = DynamicNetwork.from_meshes(paper_scene(rigid_sphere=rigid))
        length = net.mean_edge_length()
        rows, states = [], {}
        for label, call in (
            ("direct schur", lambda net=net: solve_equilibrium(net, method="schur")),
            ("direct kkt", lambda net=net: solve_equilibrium(net, method="kkt")),
            (f"rounds {args.engine}",
             lambda net=net: dynnet.run(net, engine=args.engine, max_rounds=max_rounds)),
        ):  # fmt: skip
            started = time.perf_counter()
            result = call()
            wall = time.perf_counter() - started
            states[label] = (net.positions(), pressed(net))
            rows.append((label, result, wall))
        reference, reference_pressed = states["direct schur"]
        for label, result, wall in rows:
            x, touching = states[label]
            distance = np.linalg.norm(x - reference, axis=1)
            lines.append(
                f"| {scene} | {label} ({result.status}) | {result.rounds} | {wall:.2f} | "
                f"{result.max_penetration:.4f} | {result.max_residual_force:.4f} | "
                f"{result.eps2:.4f} | {len(touching)} ({len(touching ^ reference_pressed)} "
                f"differ) | {distance.max():.4f} | {distance.mean():.5f} | "
                f"{distance.max() / length:.2%} | {distance.mean() / length:.3%} |"
            )
        print(f"# {scene}: {net!r}, mean edge length L = {length:.3f}", flush=True)
    print()
    print("\n".join(lines))
    print("\ndistances are to the direct (schur) solution; 'pressed' counts vertices with a "
          "contact force > 0 and how many of them differ from the direct solution's")  # fmt: skip


if __name__ == "__main__":
    main()
