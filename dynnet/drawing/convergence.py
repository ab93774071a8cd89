"""Convergence curves of a run (section 2.12: the termination measures, round by round)."""

from __future__ import annotations

import numpy as np

from dynnet.drawing._canvas import as_results, new_figure

__all__ = ["draw_convergence"]

#: the panels: name, history fields (label), title, log scale, report key of the threshold
PANELS = (
    ("max_penetration", (("max_penetration", "max depth"),), "max penetration depth", True,
     "eps1"),
    ("max_force", (("max_force", "mobile nodes"), ("max_force_all", "all nodes")), "max force",
     True, "eps2"),
    ("penetrating", (("penetrating", "inside another object"),
                     ("contacts", "chi2 non-empty")), "penetrating vertices", False, None),
    ("alpha", (("alpha", "alpha"),), "alpha (step size)", True, None),
)  # fmt: skip


def _draw_zeros(ax, rounds, values, colour):
    """Rounds where a log-scale value is 0: triangles along the bottom of the panel."""
    from matplotlib.transforms import blended_transform_factory

    zero = np.asarray(values) == 0
    if not zero.any():
        return []
    where = blended_transform_factory(ax.transData, ax.transAxes)
    return ax.plot(np.asarray(rounds)[zero], np.full(int(zero.sum()), 0.02), transform=where,
                   linestyle="none", marker="v", markersize=4, color=colour, clip_on=False,
                   label="0 (below the log scale)")  # fmt: skip


def _plain(value: float, _position) -> str:
    return f"{value:g}"


def _spans_decades(series) -> bool:
    """A log scale is worth it when the positive values span more than a factor of 10."""
    positive = np.concatenate([v[v > 0] for v in series] or [np.zeros(0)])
    return bool(positive.size) and float(positive.max()) > 10.0 * float(positive.min())


def draw_convergence(data, axes=None):
    """Per-round curves: max penetration, max force, penetrating count, alpha (log scales for
    depth, force and alpha when their values span more than a factor of 10; rounds where a
    log-scale value is 0 are marked along the panel's bottom; the thresholds eps1 and eps2
    dotted).

    Parameters
    ----------
    data : Results, RunResult or results directory
    axes : sequence of 4 matplotlib Axes, optional
        A 2 x 2 grid is made without them.

    Returns
    -------
    dict of str -> list of Line2D
        By panel: ``"max_penetration"``, ``"max_force"``, ``"penetrating"``, ``"alpha"``; the
        first lines of each are the curves, in the order of :data:`PANELS`.
    """
    from matplotlib.ticker import FuncFormatter, NullLocator

    res = as_results(data)
    history = res.history
    if axes is None:
        figure = new_figure()
        axes = figure.subplots(2, 2, sharex=True).ravel()
        figure.subplots_adjust(hspace=0.3, wspace=0.3)
    axes = list(axes)
    rounds = history.get("round", np.arange(len(history.get("max_penetration", []))))
    marker = "." if len(rounds) <= 200 else None
    drawn = {}
    for i, (ax, (panel, fields, title, log, threshold)) in enumerate(
        zip(axes, PANELS, strict=False)
    ):
        lines = []
        present = [(name, label) for name, label in fields if name in history]
        values = {name: np.asarray(history[name], dtype=float) for name, _ in present}
        log = log and _spans_decades(values.values())
        for name, label in present:
            shown = np.where(values[name] > 0, values[name], np.nan) if log else values[name]
            (line,) = ax.plot(rounds, shown, marker=marker, markersize=3, label=label)
            lines.append(line)
            if log:
                lines.extend(_draw_zeros(ax, rounds, values[name], line.get_color()))
        if log:
            ax.set_yscale("log")
            ax.yaxis.set_minor_locator(NullLocator())  # a tick costs ~3 ms to lay out
            ax.yaxis.set_major_formatter(FuncFormatter(_plain))  # "0.01": no mathtext to parse
        value = res.report.get(threshold) if threshold else None
        if value is not None:
            lines.append(ax.axhline(value, color="grey", linestyle=":",
                                    label=f"{threshold} = {value:.3g}"))  # fmt: skip
        if len(lines) > 1:
            ax.legend(fontsize="small")
        ax.set_title(title)
        if i >= 2:
            ax.set_xlabel("round")
        ax.grid(True, alpha=0.3)
        drawn[panel] = lines
    status = res.report.get("status")
    if status is not None:
        mode = res.report.get("mode")
        axes[0].figure.suptitle(f"{status} after {res.report.get('rounds')} rounds"
                                + (f" (mode {mode!r})" if mode else ""))  # fmt: skip
    return drawn
