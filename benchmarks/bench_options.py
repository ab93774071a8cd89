"""What each option of the converging mode changes, on the paper's scene (docs/options.md).

For every option: the literal paper with that one fix switched on, and the converging mode with
that one fix switched off, run to termination (or max_rounds) with the vectorised engine. Prints a
table and, with ``--figures DIR``, writes one convergence figure per option.

    python benchmarks/bench_options.py [--max-rounds 1000] [--figures docs/figures]
"""

from __future__ import annotations

import argparse
import math
import time
import warnings

import numpy as np

import dynnet
from dynnet.meshes import paper_scene
from dynnet.solve.scheduler import StabilityWarning

SURFACE = {"correspondence": "surface", "band": 0.08, "hysteresis": 0.02}

#: option -> [(label, mode, options)], the first two the literal paper and the converging mode
EXPERIMENTS = {
    "correspondence": [
        ("paper + surface points", "paper", {"correspondence": "surface"}),
    ],
    "band": [
        ("paper + surface points + band", "paper", SURFACE),
        ("converging - band/hysteresis", "converging", {"band": 0.0, "hysteresis": 0.0}),
    ],
    "contact": [
        ("paper + surface + force contact", "paper", {**SURFACE, "contact": "force"}),
        ("converging - force contact", "converging", {"contact": "transmitted"}),
    ],
    "split": [("paper + conserving split", "paper", {"split": "conserving"})],
    "correction": [("paper + half correction", "paper", {"correction": "half"})],
    "internal_weights": [
        ("paper + newton weights", "paper", {"internal_weights": "newton"}),
        ("converging + newton weights", "converging", {"internal_weights": "newton"}),
    ],
    "depth": [
        ("paper + depth before", "paper", {"depth": "before"}),
        ("converging - depth before", "converging", {"depth": "after"}),
    ],
    "balance_over": [
        ("paper + balance over mobile", "paper", {"balance_over": "mobile"}),
        ("converging - mobile (all)", "converging", {"balance_over": "all"}),
    ],
    "step": [
        ("paper + auto step", "paper", {"step": "auto"}),
        ("converging - auto (alpha 0.1)", "converging", {"step": "schedule"}),
        ("converging + adaptive", "converging", {"step": "adaptive"}),
    ],
    "momentum": [
        ("converging - momentum", "converging", {"momentum": 0.0}),
        ("converging + momentum auto", "converging", {"momentum": "auto"}),
    ],
    "margin": [("converging + margin 0.05", "converging", {"margin": 0.05})],
}


def run_one(mode: str, options: dict, max_rounds: int):
    net = dynnet.DynamicNetwork.from_meshes(paper_scene())
    start = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", StabilityWarning)
        result = dynnet.run(net, mode=mode, options=options, engine="vectorized",
                            max_rounds=max_rounds)  # fmt: skip
    return result, time.perf_counter() - start


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--max-rounds", type=int, default=1000)
    parser.add_argument("--figures", default=None, help="write one PNG per option here")
    parser.add_argument("--only", nargs="*", default=None, help="options to run")
    args = parser.parse_args(argv)
    baselines = {
        "paper": run_one("paper", {}, args.max_rounds),
        "converging": run_one("converging", {}, args.max_rounds),
    }
    header = (f"{'variant':34} {'status':10} {'rounds':>6} {'solve s':>8} {'max pen':>9} "
              f"{'max F':>10} {'F all':>9} {'contacts':>8}")  # fmt: skip
    print(header)
    print("-" * len(header))

    def row(label, result, seconds):
        last = result.history[-1]
        print(f"{label:34} {result.status:10} {result.rounds:6d} {seconds:8.2f} "
              f"{last.max_penetration:9.4g} {last.max_force:10.4g} {last.max_force_all:9.4g} "
              f"{last.contacts:8d}")  # fmt: skip

    for name, (result, seconds) in baselines.items():
        row(f"[{name} mode]", result, seconds)
    print(f"eps1 = {baselines['converging'][0].eps1:.4g}, eps2 = "
          f"{baselines['converging'][0].eps2:.4g}")  # fmt: skip
    for option, variants in EXPERIMENTS.items():
        if args.only and option not in args.only:
            continue
        runs = []
        for label, mode, options in variants:
            result, seconds = run_one(mode, options, args.max_rounds)
            row(label, result, seconds)
            runs.append((label, result))
        if args.figures:
            figure(option, [("paper mode", baselines["paper"][0]),
                            ("converging mode", baselines["converging"][0])] + runs,
                   args.figures)  # fmt: skip


def figure(option: str, runs, directory: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), constrained_layout=True)
    for label, result in runs:
        h = result.history_arrays()
        rounds = np.arange(len(h["max_force"]))
        style = "--" if label.endswith("mode") else "-"
        for ax, key in zip(axes, ("max_penetration", "max_force"), strict=True):
            values = np.where(np.isfinite(h[key]), h[key], math.nan)
            ax.semilogy(rounds, np.maximum(values, 1e-6), style, label=f"{label} ({result.status})")
    axes[0].axhline(runs[1][1].eps1, color="grey", lw=0.8, ls=":")
    axes[1].axhline(runs[1][1].eps2, color="grey", lw=0.8, ls=":")
    axes[0].set(title="deepest penetration", xlabel="round")
    axes[1].set(title="largest force on a mobile node", xlabel="round")
    axes[1].legend(fontsize=7, loc="upper right")
    fig.suptitle(f"option {option!r} on the paper's scene")
    fig.savefig(f"{directory}/option-{option}.png", dpi=80)
    plt.close(fig)


if __name__ == "__main__":
    main()
