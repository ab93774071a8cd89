"""The figure of a study: each outcome against each varied parameter (``dynnet plot STUDY_DIR``).

One PNG, ``study.png``: a column per varied parameter, a row per outcome (each object's max
displacement ``|chi1 - P|``, the rounds, the solve seconds). In a column, the cases that share
the other parameters' values are joined by a line (one line per value of them, in a grid); a
parameter spanning a factor of 10 or more (a stiffness) is drawn on a logarithmic axis; a filled
marker is a certified run (``converged``), a hollow one any other status. Failed cases
have no outcome and are left out (the table lists them with their error).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from dynnet.errors import InputError
from dynnet.files.atomic import write_atomically

__all__ = ["STUDY_FIGURE", "plot_study"]

#: The file :func:`plot_study` writes.
STUDY_FIGURE = "study.png"


def _outcomes(rows: list) -> list[tuple[str, str]]:
    """``(column, axis label)`` of the outcomes drawn: each object's max displacement, the rounds
    and the solve time."""
    columns = [c for c in (rows[0] if rows else {}) if c.startswith("max_displacement.")]
    for row in rows[1:]:
        columns.extend(c for c in row if c.startswith("max_displacement.") and c not in columns)
    named = [(c, f"max |chi1 - P| of {c.split('.', 1)[1]}") for c in columns]
    direct = any(row.get("engine") == "direct" for row in rows)
    rounds = "rounds (direct: outer iterations)" if direct else "rounds"
    return [*named, ("rounds", rounds), ("solve_s", "solve s")]


def _number(value) -> float | None:
    if isinstance(value, bool) or value is None:
        return None
    if isinstance(value, (int, float)):
        return float(value)
    return None


def plot_study(directory: str | os.PathLike, out: str | os.PathLike | None = None) -> dict:
    """Draw ``study.png`` of the study directory ``directory`` into ``out`` (default the
    directory); returns ``{"study.png": path}``.

    A parameter whose values are not numbers (a string, a vector) is drawn against the values'
    positions, labelled with them.
    """
    from dynnet.drawing._canvas import COLOURS, new_figure
    from dynnet.drawing.figures import _save
    from dynnet.study.runner import STUDY_FILE, read_table

    directory = Path(directory)
    try:
        description = json.loads((directory / STUDY_FILE).read_text(encoding="utf-8"))
    except (OSError, ValueError) as error:
        raise InputError(f"{str(directory)!r}: no readable {STUDY_FILE} ({error}); not a "
                         "dynnet study directory") from None  # fmt: skip
    parameters = list(description.get("parameters", []))
    rows = [row for row in read_table(directory) if row.get("status") != "failed"]
    if not rows:
        raise InputError(f"{str(directory)!r}: no case has finished without failing: nothing "
                         "to plot (see table.csv for the errors)")  # fmt: skip
    outcomes = _outcomes(rows)
    size = (4.2 * len(parameters) + 1.0, 2.6 * len(outcomes) + 0.8)
    figure = new_figure(size)
    axes = figure.subplots(len(outcomes), len(parameters), squeeze=False)
    for j, parameter in enumerate(parameters):
        positions, labels = _positions([row.get(parameter) for row in rows])
        others = [p for p in parameters if p != parameter]
        groups: dict[tuple, list[int]] = {}
        for i, row in enumerate(rows):
            groups.setdefault(tuple(row.get(p) for p in others), []).append(i)
        logarithmic = labels is None and min(positions) > 0 and max(positions) >= 10 * min(
            positions)  # fmt: skip
        for r, (column, label) in enumerate(outcomes):
            ax = axes[r][j]
            for g, (key, members) in enumerate(sorted(groups.items(), key=_order)):
                members = sorted(members, key=lambda i: positions[i])
                xs = [positions[i] for i in members]
                ys = [_number(rows[i].get(column)) for i in members]
                ys = [float("nan") if y is None else y for y in ys]
                colour = COLOURS[g % len(COLOURS)]
                name = ", ".join(f"{p} = {v}" for p, v in zip(others, key, strict=True))
                ax.plot(xs, ys, "-", color=colour, linewidth=1.0, label=name or None)
                certified = [rows[i].get("status") == "converged" for i in members]
                for x, y, ok in zip(xs, ys, certified, strict=True):
                    ax.plot([x], [y], "o", color=colour, markerfacecolor=colour if ok else "none")
            if labels is not None:
                ax.set_xticks(range(len(labels)), labels)
            elif logarithmic:  # a stiffness ratio: 1, 3, 10 evenly apart
                ax.set_xscale("log")
                ticks = sorted(set(positions))
                ax.set_xticks(ticks, [f"{t:g}" for t in ticks])
                ax.minorticks_off()
            if r == len(outcomes) - 1:
                ax.set_xlabel(parameter)
            if j == 0:
                ax.set_ylabel(label)
            ax.grid(True, alpha=0.3)
        if others and len(groups) <= 8:
            axes[0][j].legend(fontsize="x-small", loc="best")
    figure.suptitle(f"study {description.get('name')!r}: {len(rows)} cases (filled: "
                    "converged, certified)")  # fmt: skip
    figure.tight_layout()
    target = Path(directory if out is None else out)
    target.mkdir(parents=True, exist_ok=True)
    written = write_atomically(target / STUDY_FIGURE, lambda p: _save(figure, p))
    return {STUDY_FIGURE: written}


def _order(group: tuple) -> tuple:
    """Groups in the order of their values: numbers by value, before anything else by text."""
    key, _ = group
    return tuple((0, n, "") if (n := _number(v)) is not None else (1, 0.0, str(v)) for v in key)


def _positions(values: list) -> tuple[list[float], list[str] | None]:
    """x positions of a parameter's values: the numbers themselves, else their ranks with the
    values as tick labels."""
    numbers = [_number(v) for v in values]
    if all(n is not None for n in numbers):
        return numbers, None  # type: ignore[return-value]
    distinct = sorted({str(v) for v in values})
    return [float(distinct.index(str(v))) for v in values], distinct
