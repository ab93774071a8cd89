"""Convergence curves of a run (section 2.12: the termination measures, round by round), with the
notes a reader needs: why alpha may exceed the plain stability limit, the rounds with nothing in
contact, what the "all nodes" force holds."""

from __future__ import annotations

import numpy as np

from dynnet.drawing._canvas import as_results, new_figure
from dynnet.vocabulary import legend

__all__ = ["draw_convergence"]

#: the panels: name, history fields (label), title, log scale, report key of the threshold
PANELS = (
    ("max_penetration", (("max_penetration", "max depth"),), "max penetration depth", True,
     "eps1"),
    ("max_force", (("max_force", "mobile nodes"),
                   ("max_force_all", "all nodes (with the fixed nodes' reaction)")),
     "max force", True, "eps2"),
    ("penetrating", (("penetrating", legend("penetrating")), ("contacts", legend("in contact"))),
     "vertices penetrating / in contact", False, None),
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


def constant_alpha(history) -> float | None:
    """alpha when every step of the history used the same one (the final state's NaN aside),
    else None."""
    alpha = np.asarray(history.get("alpha", []), dtype=float)
    alpha = alpha[np.isfinite(alpha)]
    if not alpha.size or not np.allclose(alpha, alpha[0], rtol=1e-12, atol=0.0):
        return None
    return float(alpha[0])


def quiet_rounds(history) -> tuple[int, int] | None:
    """``(first, last)``: the rounds right after round 0 in which no vertex was in contact
    (``contacts`` 0), when round 0 had some; None otherwise."""
    contacts = np.asarray(history.get("contacts", []))
    rounds = np.asarray(history.get("round", np.arange(len(contacts))))
    if len(contacts) < 2 or contacts[0] == 0 or contacts[1] != 0:
        return None
    nonzero = np.flatnonzero(contacts[1:] != 0)
    end = int(nonzero[0]) if len(nonzero) else len(contacts) - 1
    return int(rounds[1]), int(rounds[end])


def notes(report: dict, history) -> list[str]:
    """The sentences the figure adds under its panels (what a reader would otherwise ask)."""
    said = []
    settings = report.get("settings") or {}
    alpha, limit = constant_alpha(history), settings.get("stability_limit")
    momentum = settings.get("momentum") or 0.0
    if alpha is not None:
        line = f"alpha = {alpha:.4g} in every round (not drawn)."
        if limit:
            line += (f" The plain step is stable below 2 / lambda_max = {limit:.4g}"
                     + (f"; heavy-ball momentum mu = {momentum:g} raises the limit to "
                        f"2 (1 + mu) / lambda_max = {limit * (1 + momentum):.4g}"
                        if momentum else "") + ".")  # fmt: skip
        said.append(line)
    steps = np.asarray(history.get("alpha", []), dtype=float)
    if report.get("engine") == "direct" and not np.isfinite(steps).any():
        said.append("The direct engine solves for the equilibrium in outer iterations (an active "
                    "set of contacts): no step size alpha.")  # fmt: skip
    quiet = quiet_rounds(history)
    if quiet is not None:
        said.append(f"Rounds {quiet[0]}-{quiet[1]} (shaded): no vertex in contact; the correction "
                    "of round 0 moved the penetrating vertices out, the internal forces bring "
                    "the surfaces back.")  # fmt: skip
    if "max_force_all" in history:
        said.append(
            "All nodes: the fixed nodes too, whose force is the reaction that holds "
            "the bodies; it stays, while the mobile nodes' force must fall below eps2."
        )
    status = report.get("status")
    if status == "converged":
        said.append(
            "Converged: the termination rule of section 2.12 held (depth below eps1, "
            "every mobile node's force below eps2) and the certificate passed."
        )
    return said


def draw_convergence(data, axes=None):
    """Per-round curves: max penetration, max force, vertices penetrating / in contact, alpha (log
    scales for depth, force and alpha when their values span more than a factor of 10; rounds
    where a log-scale value is 0 are marked along the panel's bottom; the thresholds eps1 and
    eps2 dotted; the rounds with nothing in contact after round 0 shaded). Made without
    ``axes``, the figure says in words (:func:`notes`) what the curves do not: a constant
    alpha is then not drawn but stated, with the stability limits.

    Parameters
    ----------
    data : Results, RunResult or results directory
    axes : sequence of up to 4 matplotlib Axes, optional
        A 2 x 2 grid (and the notes below it) is made without them.

    Returns
    -------
    dict of str -> list of artists
        By panel: ``"max_penetration"``, ``"max_force"``, ``"penetrating"``, ``"alpha"``; the
        first lines of each are the curves, in the order of :data:`PANELS` (``"alpha"`` is empty
        when alpha was constant and the figure was made here); ``"notes"``: the Text of the
        notes (empty with ``axes``).
    """
    from matplotlib.ticker import FuncFormatter, NullLocator

    res = as_results(data)
    history = res.history
    made = axes is None
    panels = PANELS
    if made:
        figure = new_figure()
        alpha = np.asarray(history.get("alpha", []), dtype=float)
        if constant_alpha(history) is not None or not np.isfinite(alpha).any():  # in the notes
            axes = figure.subplots(1, 3, sharex=True)
            figure.subplots_adjust(wspace=0.3, left=0.07, right=0.98, top=0.86, bottom=0.5)
            panels = PANELS[:3]
        else:
            axes = figure.subplots(2, 2, sharex=True).ravel()
            figure.subplots_adjust(hspace=0.3, wspace=0.3, top=0.9, bottom=0.3)
    axes = list(axes)
    rounds = history.get("round", np.arange(len(history.get("max_penetration", []))))
    unit = "outer iteration" if res.report.get("engine") == "direct" else "round"
    marker = "." if len(rounds) <= 200 else None
    quiet = quiet_rounds(history)
    drawn = {name: [] for name, *_ in PANELS}
    for i, (ax, (panel, fields, title, log, threshold)) in enumerate(
        zip(axes, panels, strict=False)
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
        if quiet is not None and panel != "alpha":
            ax.axvspan(quiet[0] - 0.5, quiet[1] + 0.5, color="#dddddd", zorder=0, linewidth=0)
        if len(lines) > 1 and made and len(axes) == 3:  # a row of panels: legends below them
            ax.legend(fontsize="x-small", loc="upper center", bbox_to_anchor=(0.5, -0.14),
                      frameon=False)  # fmt: skip
        elif len(lines) > 1:
            ax.legend(fontsize="small", loc="best")
        ax.set_title(title, y=1.0)  # a fixed place: no layout of the ticks to find one
        if i >= len(axes) - 2 or len(axes) == 3:
            ax.set_xlabel(unit)
        ax.grid(True, alpha=0.3)
        drawn[panel] = lines
    figure = axes[0].figure
    status = res.report.get("status")
    if status is not None:
        mode = res.report.get("mode")
        figure.suptitle(f"{status} after {res.report.get('rounds')} {unit}s"
                        + (f" (mode {mode!r})" if mode else ""))  # fmt: skip
    drawn["notes"] = []
    if made:
        import textwrap

        said = notes(res.report, history)
        text = "\n".join(textwrap.fill(line, 115, subsequent_indent="  ") for line in said)
        top = 0.3 if len(axes) == 3 else 0.2
        drawn["notes"] = [figure.text(0.05, top, text, va="top", ha="left", fontsize="small")]
    return drawn
