"""Rounds against resolution: the single level, its accelerations and the multilevel rounds.

    python benchmarks/bench_multilevel.py [--scales 1 2 4] [--max-rounds 1500]
                                          [--figure docs/figures/multilevel-residual.png]

The paper's scene refined by f (``bench_scaling.py``'s scenes: f = 1, 2, 4 have 2,564, 10,244
and 40,964 surface vertices), ``dynnet.run(engine="vectorized")`` in the converging mode with:

* ``1 level``: the default rounds (heavy-ball momentum 0.7, the spectrum's step);
* ``1 level, momentum auto``: Polyak's optimal heavy ball for the spectrum bounds of
  ``dynnet.solve.stability`` (the acceleration of the transition that needs no coarse network);
* ``N levels``: ``options={"levels": N}`` (dynnet/solve/engines/multilevel.py), momentum 0.3 and
  Anderson mixing of 3 rounds (their defaults); ``4 levels, no Anderson`` without the mixing.

Per row: status (and the certificate's verdict), rounds, wall time from the built network to the
certified result, the coarse networks' sizes and rebuilds, and rounds / the 1x rounds of the same
variant (the target: <= 1.3 at f = 4). The figure draws the residual (the larger of the deepest
penetration / eps1 and the largest mobile force / eps2) against rounds, one panel per f, one line
per variant. Prints the machine and the library versions. BLAS runs single-threaded.
"""

from __future__ import annotations

import os

for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from importlib.metadata import version  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))

VARIANTS = {
    "1 level": {},
    "1 level, momentum auto": {"momentum": "auto"},
    "2 levels": {"levels": 2},
    "3 levels": {"levels": 3},
    "4 levels, no Anderson": {"levels": 4, "anderson": "off"},
    "4 levels": {"levels": 4},
}


def versions() -> str:
    names = ("numpy", "scipy", "cholespy", "libigl")
    found = []
    for name in names:
        try:
            found.append(f"{name} {version(name)}")
        except Exception:  # noqa: BLE001 - a missing optional library is reported as such
            found.append(f"{name} -")
    return (f"{platform.node()}, {platform.processor() or platform.machine()}, "
            f"{os.cpu_count()} cores, load {os.getloadavg()[0]:.1f}; Python "
            f"{platform.python_version()}, " + ", ".join(found))  # fmt: skip


def measure(scales, variants, max_rounds):
    from bench_scaling import scene

    import dynnet
    from dynnet import DynamicNetwork
    from dynnet.solve.scheduler import stall_merit

    rows = []
    for scale in scales:
        net = DynamicNetwork.from_meshes(scene(scale, "proportional"))
        for label in variants:
            options = VARIANTS[label]
            started = time.perf_counter()
            scheduler = dynnet.Scheduler(net, engine="vectorized", options=options,
                                         max_rounds=max_rounds)  # fmt: skip
            result = scheduler.run()
            wall = time.perf_counter() - started
            engine = scheduler.engine
            merits = [stall_merit(r, result.eps1, result.eps2, "mobile") for r in result.history]
            rows.append({
                "scale": scale, "nodes": net.n_nodes, "variant": label, "status": result.status,
                "certified": result.certificate.passed, "rounds": result.rounds, "wall": wall,
                "sizes": getattr(engine, "sizes", None),
                "rebuilds": getattr(engine, "rebuilds", None),
                "momentum": scheduler.momentum, "merits": merits,
                "anderson": scheduler.options["anderson"],
            })  # fmt: skip
            print(f"# {scale} {label}: {result.status} {result.rounds} {wall:.1f} s",
                  file=sys.stderr, flush=True)  # fmt: skip
    return rows


def table(rows) -> str:
    first = {r["variant"]: r["rounds"] for r in rows if r["scale"] == rows[0]["scale"]}
    lines = [
        "| f | nodes | variant | status | certified | rounds | rounds / 1x | wall s | networks "
        "(nodes) | rebuilds | momentum | anderson |",
        "|---:|---:|---|---|---|---:|---:|---:|---|---:|---:|---:|",
    ]
    for r in rows:
        sizes = " / ".join(f"{s:,}" for s in r["sizes"]) if r["sizes"] else "-"
        ratio = r["rounds"] / first[r["variant"]] if first.get(r["variant"]) else float("nan")
        lines.append(
            f"| {r['scale']:g} | {r['nodes']:,} | {r['variant']} | {r['status']} | "
            f"{'yes' if r['certified'] else 'NO'} | {r['rounds']} | {ratio:.2f} | "
            f"{r['wall']:.2f} | {sizes} | {r['rebuilds'] if r['rebuilds'] is not None else '-'} "
            f"| {r['momentum']:.3g} | {r.get('anderson', 'off')} |"
        )
    return "\n".join(lines)


def figure(rows, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scales = sorted({r["scale"] for r in rows})
    fig, axes = plt.subplots(1, len(scales), figsize=(4.2 * len(scales), 3.6), squeeze=False)
    for ax, scale in zip(axes[0], scales, strict=True):
        for r in rows:
            if r["scale"] == scale:
                ax.semilogy(r["merits"], label=f"{r['variant']} ({r['rounds']})", lw=1.2)
        ax.axhline(1.0, color="grey", lw=0.8, ls=":")
        ax.set_title(f"paper scene, f = {scale:g}")
        ax.set_xlabel("round")
        ax.set_ylabel("residual: max(depth / eps1, force / eps2)")
        ax.legend(fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scales", type=float, nargs="+", default=[1.0, 2.0, 4.0])
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    parser.add_argument("--max-rounds", type=int, default=1500)
    parser.add_argument("--figure", type=Path, default=None)
    parser.add_argument("--save", type=Path, default=None, help="write the rows (JSON) here")
    parser.add_argument("--draw", type=Path, nargs="+", default=None,
                        help="no runs: the table and figure of rows saved earlier")  # fmt: skip
    args = parser.parse_args(argv)
    if args.draw:
        rows = [row for path in args.draw for row in json.loads(path.read_text())]
    else:
        print(versions())
        rows = measure(args.scales, args.variants, args.max_rounds)
    if args.save is not None:
        args.save.write_text(json.dumps(rows))
    print(table(rows))
    if args.figure is not None:
        figure(rows, args.figure)


if __name__ == "__main__":
    main()
