"""The literal paper next to the converging mode, the figure a class starts with
(``dynnet run SCENARIO --out DIR --compare-modes``): each mode's deformation (the section through
the contact, both drawn in one window) above the depth and the force against the rounds, both
modes on each panel."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from dynnet.drawing._canvas import DPI, as_results, new_figure
from dynnet.drawing.convergence import _plain
from dynnet.drawing.figures import PNG_COMPRESSION
from dynnet.drawing.meshes import contact_window, draw_section
from dynnet.files.atomic import write_atomically

__all__ = ["COMPARE_FILE", "COMPARED_MODES", "draw_comparison", "write_comparison"]

#: the modes compared, in the order drawn: the paper as written, then the one that converges
COMPARED_MODES = ("paper", "converging")
#: the figure's file name in the comparison directory
COMPARE_FILE = "compare-modes.png"
#: a mode's line colour on the curve panels
MODE_COLOURS = {"paper": "#b2182b", "converging": "#2166ac"}


def _window(results: dict) -> tuple[float, float, float, float]:
    """One x-z window for every section: around the contact of the run that converged (else of
    the first), which a diverged run's blown-up surfaces may leave."""
    ordered = sorted(results.values(), key=lambda res: res.report.get("status") != "converged")
    for res in ordered:
        window = contact_window(res, pad=0.3)
        if window is not None:  # made square: the panels keep equal scales on x and z
            x0, x1, z0, z1 = window
            half = max(x1 - x0, z1 - z0) / 2.0
            x, z = (x0 + x1) / 2.0, (z0 + z1) / 2.0
            return (x - half, x + half, z - half, z + half)
    points = ordered[0].rest_positions[:, [0, 2]]
    lo, hi = points.min(axis=0), points.max(axis=0)
    return (float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1]))


def _summary(res) -> str:
    report = res.report
    return f"{report.get('status')} after {report.get('rounds')} rounds"


def draw_comparison(results: dict, figure=None) -> dict:
    """Draw the modes' results (``{mode: Results, RunResult or results directory}``) side by
    side: top, one section panel per mode (before dashed, after solid, in one window); bottom,
    the max penetration depth and the max force on mobile nodes against the rounds, one line per
    mode, with eps1 and eps2.

    Returns
    -------
    dict
        ``"sections"``: {mode: Axes}; ``"depth"``, ``"force"``: {mode: Line2D}.
    """
    from matplotlib.lines import Line2D
    from matplotlib.ticker import FuncFormatter, NullLocator

    results = {mode: as_results(data) for mode, data in results.items()}
    if figure is None:
        figure = new_figure()
    grid = figure.add_gridspec(2, len(results), height_ratios=(1.3, 1.0), hspace=0.3, wspace=0.25,
                               left=0.08, right=0.97, top=0.84, bottom=0.07)  # fmt: skip
    x0, x1, z0, z1 = _window(results)
    drawn = {"sections": {}, "depth": {}, "force": {}}
    for column, (mode, res) in enumerate(results.items()):
        ax = figure.add_subplot(grid[0, column])
        lines = draw_section(res, ax, legend=False)
        ax.set_xlim(x0, x1)
        ax.set_ylim(z0, z1)
        ax.set_title(f"mode {mode!r}: {_summary(res)}", fontsize="medium")
        drawn["sections"][mode] = ax
    first = next(iter(results.values()))
    styles = ("--", "-") * len(first.names)  # draw_section: before, after, per object
    handles = [Line2D([], [], color=line.get_colors()[0], linestyle=style)
               for line, style in zip(lines, styles, strict=True)]  # fmt: skip
    labels = [f"{name} {state}" for name in first.names
              for state in ("before (rest positions P)", "after (final chi1)")]  # fmt: skip
    figure.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 0.935), ncol=4,
                  frameon=False, fontsize="small")  # fmt: skip
    panels = (("depth", "max_penetration", "max penetration depth", "eps1"),
              ("force", "max_force", "max force on the mobile nodes", "eps2"))  # fmt: skip
    half = max(len(results) // 2, 1)
    for column, (key, field, title, threshold) in enumerate(panels):
        ax = figure.add_subplot(grid[1, column * half : (column + 1) * half]
                                if len(results) > 1 else grid[1, 0])  # fmt: skip
        for mode, res in results.items():
            values = np.asarray(res.history.get(field, []), dtype=float)
            rounds = res.history.get("round", np.arange(len(values)))
            shown = np.where(values > 0, values, np.nan)  # 0 is below the log scale
            (line,) = ax.plot(rounds, shown, color=MODE_COLOURS.get(mode), label=mode)
            drawn[key][mode] = line
        value = next((r.report.get(threshold) for r in results.values()
                      if r.report.get(threshold) is not None), None)  # fmt: skip
        if value is not None:
            ax.axhline(value, color="grey", linestyle=":", label=f"{threshold} = {value:.3g}")
        ax.set_yscale("log")
        ax.yaxis.set_minor_locator(NullLocator())
        ax.yaxis.set_major_formatter(FuncFormatter(_plain))
        ax.set_title(title, fontsize="medium")
        ax.set_xlabel("round")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small", loc="best")
    figure.suptitle("the paper's rules as written next to the converging mode\nthe section "
                    "through the contact (one window); depth and force by round (log scales, 0 "
                    "not drawn)", fontsize="medium")  # fmt: skip
    return drawn


def write_comparison(directory: str | os.PathLike, results: dict) -> Path:
    """Draw :func:`draw_comparison` into ``directory / COMPARE_FILE``, atomically."""
    figure = new_figure()
    draw_comparison(results, figure)
    path = Path(directory) / COMPARE_FILE
    write_atomically(path, lambda tmp: figure.savefig(
        tmp, format="png", dpi=DPI, pil_kwargs={"compress_level": PNG_COMPRESSION}))  # fmt: skip
    return path
