"""Looking inside: one way to show any dynnet object as a table (terminal, rich, notebook).

Every inspectable object (a node, an edge, the network, a run and its rounds, a material, a trace,
an explanation) describes itself as a few :class:`Table` objects; this module renders them:

* ``str(obj)`` / ``print(obj)``: plain text, aligned columns (deterministic: doctests use it);
* ``rich.print(obj)`` or a rich console: a rich table (``__rich__``; rich is optional);
* a notebook cell: an HTML table (``_repr_html_``).

``repr(obj)`` stays one short line.

>>> import dynnet
>>> print(dynnet.Material(k=2.0, h=0.25))
Material
field  value
-----  ---------------------------------------------------------------------
k      2
h      0.25
K_inv  [[0.5, -0.125, -0.125], [-0.125, 0.5, -0.125], [-0.125, -0.125, 0.5]]
"""

from __future__ import annotations

import html
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "Inspectable", "Table", "elide", "fields", "format_value", "history_table", "jsonable",
    "to_html", "to_markdown", "to_rich", "to_text",
]  # fmt: skip


def jsonable(value):
    """Plain JSON values: numpy scalars and arrays converted, non-finite floats as None, other
    objects as their ``repr`` (report.json, the trace's and the explanations' JSON).

    >>> jsonable({"a": np.array([1.0, np.inf]), 2: (np.int64(3), None)})
    {'a': [1.0, None], '2': [3, None]}
    """
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        value = float(value)
        return value if math.isfinite(value) else None
    if value is None or isinstance(value, str):
        return value
    return repr(value)


def format_value(value) -> str:
    """One cell: floats with 6 significant digits, vectors as ``[x, y, z]``, None as ``-``.

    >>> format_value(0.1 + 0.2), format_value(np.array([1.0, 0.5, -2e-9])), format_value(None)
    ('0.3', '[1, 0.5, -2e-09]', '-')
    """
    if value is None:
        return "-"
    if isinstance(value, (bool, np.bool_)):
        return str(bool(value))
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        value = float(value) + 0.0  # no "-0"
        if math.isnan(value):
            return "nan"
        return f"{value:.6g}"
    if isinstance(value, np.ndarray) or (
        isinstance(value, (list, tuple)) and value and not isinstance(value[0], str)
    ):
        return "[" + ", ".join(format_value(v) for v in np.asarray(value, dtype=object)) + "]"
    if isinstance(value, (set, frozenset)):
        return "{" + ", ".join(format_value(v) for v in sorted(value)) + "}"
    return str(value)


@dataclass
class Table:
    """A titled table: column names, rows of cells (any values, formatted by
    :func:`format_value`), and notes printed under it."""

    title: str
    columns: Sequence[str]
    rows: list = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def cells(self) -> list[list[str]]:
        return [[format_value(v) for v in row] for row in self.rows]


def fields(title: str, pairs: Iterable[tuple[str, object]], notes=()) -> Table:
    """A two-column ``field | value`` table."""
    return Table(title, ("field", "value"), [list(p) for p in pairs], list(notes))


def elide(rows: list, head: int = 6, tail: int = 5) -> list:
    """The first ``head`` and last ``tail`` rows with a ``...`` row between (long tables)."""
    if len(rows) <= head + tail + 1:
        return rows
    width = len(rows[0])
    return rows[:head] + [["..."] + [""] * (width - 1)] + rows[-tail:]


def history_table(history: dict, title: str = "rounds") -> Table:
    """The measures of every evaluated state (section 2.12): ``history`` holds ``round``,
    ``max_penetration``, ``max_force``, ``penetrating``, ``contacts``, ``alpha`` arrays."""
    names = ("round", "max_penetration", "max_force", "penetrating", "contacts", "alpha")
    columns = [np.asarray(history[name]) for name in names]
    rows = [[c[k] for c in columns] for k in range(len(columns[0]))]
    return Table(title, ("round", "max penetration", "max force (mobile)", "penetrating",
                         "contacts", "alpha"), elide(rows))  # fmt: skip


def to_text(tables: Sequence[Table]) -> str:
    """Plain text: each table's title, its header, a rule, the rows (left-aligned columns)."""
    blocks = []
    for table in tables:
        cells = table.cells()
        widths = [max([len(c)] + [len(row[i]) for row in cells])
                  for i, c in enumerate(table.columns)]  # fmt: skip
        lines = [table.title] if table.title else []
        for row in [list(table.columns), ["-" * w for w in widths], *cells]:
            lines.append("  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)).rstrip())
        lines.extend(table.notes)
        blocks.append("\n".join(lines))
    return "\n\n".join(blocks)


def to_markdown(tables: Sequence[Table]) -> str:
    """Markdown (for handouts): each table's title as a heading, a pipe table, its notes as
    paragraphs; the first title is the page's ``##`` heading, the others ``###``.

    >>> print(to_markdown([fields("a node", [("chi3", 2), ("x | y", -0.0)])]))
    ## a node
    <BLANKLINE>
    | field | value |
    | --- | --- |
    | chi3 | 2 |
    | x \\| y | 0 |
    """
    blocks = []
    for k, table in enumerate(tables):
        lines = [f"{'##' if k == 0 else '###'} {table.title}", ""] if table.title else []
        for row in [list(table.columns), ["---"] * len(table.columns), *table.cells()]:
            lines.append("| " + " | ".join(c.replace("|", "\\|") for c in row) + " |")
        for note in table.notes:
            lines += ["", note.replace("|", "\\|")]
        blocks.append("\n".join(lines))
    return "\n\n".join(blocks)


def to_html(tables: Sequence[Table]) -> str:
    """HTML: one ``<table>`` per table with its title as caption (what notebooks show)."""
    parts = []
    for table in tables:
        head = "".join(f"<th>{html.escape(c)}</th>" for c in table.columns)
        body = "".join(
            "<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>"
            for row in table.cells()
        )
        notes = "".join(f"<p>{html.escape(n)}</p>" for n in table.notes)
        parts.append(
            f"<table><caption>{html.escape(table.title)}</caption><thead><tr>{head}</tr></thead>"
            f"<tbody>{body}</tbody></table>{notes}"
        )
    return "<div>" + "".join(parts) + "</div>"


def to_rich(tables: Sequence[Table]):
    """A rich renderable (a group of ``rich.table.Table``); needs the optional ``rich``."""
    from rich.console import Group
    from rich.table import Table as RichTable
    from rich.text import Text

    items = []
    for table in tables:
        rich_table = RichTable(title=table.title or None, title_justify="left")
        for column in table.columns:
            rich_table.add_column(column)
        for row in table.cells():
            rich_table.add_row(*row)
        items.append(rich_table)
        items.extend(Text(n) for n in table.notes)
    return Group(*items)


class Inspectable:
    """Mixin: ``str``, ``__rich__`` and ``_repr_html_`` from one method, ``_tables()``."""

    __slots__ = ()

    def _tables(self) -> list[Table]:  # pragma: no cover - every subclass defines it
        raise NotImplementedError

    def __str__(self) -> str:
        return to_text(self._tables())

    def to_markdown(self) -> str:
        """The same tables as Markdown (:func:`to_markdown`), for a handout."""
        return to_markdown(self._tables())

    def __rich__(self):
        return to_rich(self._tables())

    def _repr_html_(self) -> str:
        return to_html(self._tables())
