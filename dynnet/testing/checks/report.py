"""Every check of one state into a :class:`Report` (:func:`check_all`), printed as
a table."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from dynnet.testing.checks.contacts import action_equals_reaction, contacts_closed
from dynnet.testing.checks.forces import fixed_nodes_unmoved, free_nodes_balanced
from dynnet.testing.checks.state import _state, default_tolerances
from dynnet.testing.checks.surfaces import no_vertex_inside, surface_crossings

if TYPE_CHECKING:
    from dynnet.testing.checks.result import CheckResult

__all__ = ["Report", "check_all", "assert_all"]


@dataclass(frozen=True)
class Report:
    """All checks of one state (:func:`check_all`)."""

    results: tuple[CheckResult, ...]
    length: float
    eps1: float
    eps2: float

    @property
    def ok(self) -> bool:
        return all(r.ok for r in self.results)

    def __getitem__(self, name: str) -> CheckResult:
        for r in self.results:
            if r.name == name:
                return r
        raise KeyError(name)

    def __iter__(self):
        return iter(self.results)

    def failed(self) -> list[CheckResult]:
        return [r for r in self.results if not r.ok]

    def as_dict(self) -> dict:
        """Plain values (for JSON): per check its value, tolerance, ok, worst, message."""
        return {
            "ok": self.ok,
            "mean_edge_length": self.length,
            "eps1": self.eps1,
            "eps2": self.eps2,
            "checks": {
                r.name: {
                    "value": r.value,
                    "tolerance": r.tolerance,
                    "ok": r.ok,
                    "applicable": r.applicable,
                    "worst": r.worst,
                    "message": r.message,
                }
                for r in self.results
            },
        }

    def __str__(self) -> str:
        rows = [("check", "value", "tolerance", "result", "where / what")]
        for r in self.results:
            verdict = "ok" if r.ok else "FAILED"
            if not r.applicable:
                verdict = "n/a"
            elif r.tolerance is None:
                verdict = "info"
            rows.append((r.name, _fmt(r.value), _fmt(r.tolerance), verdict, r.message))
        widths = [max(len(row[i]) for row in rows) for i in range(4)]
        lines = []
        for j, row in enumerate(rows):
            cells = "  ".join(c.ljust(w) for c, w in zip(row[:4], widths, strict=True))
            lines.append(cells + "  " + row[4])
            if j == 0:
                lines.append("  ".join("-" * w for w in widths) + "  " + "-" * 12)
        head = (
            f"dynnet.testing.check_all: {'all checks passed' if self.ok else 'FAILED'} "
            f"(mean edge L = {self.length:.4g}, eps1 = {self.eps1:.3g}, eps2 = {self.eps2:.3g})"
        )
        return head + "\n" + "\n".join(lines)


def _fmt(x) -> str:
    if x is None:
        return "-"
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    return f"{float(x):.3g}"


def check_all(
    state,
    eps1: float | None = None,
    eps2: float | None = None,
    *,
    tolerance: float = 0.05,
    over: str = "mobile",
    max_crossings: int | None = None,
    max_volume: float | None = None,
) -> Report:
    """Run every check on a state (a mapping of arrays, a path, a Results or a RunResult).

    ``eps1`` (penetration depth, default ``0.01 L``; also the contact-gap tolerance) and
    ``eps2`` (force, default ``1e-3 min(k) L``), ``L`` the mean surface edge rest length;
    ``tolerance`` is action = reaction's relative one. Surface crossings are reported, and
    checked only against ``max_crossings`` / ``max_volume`` when given.
    """
    arrays = _state(state)
    tol = default_tolerances(arrays)
    eps1 = tol["eps1"] if eps1 is None else float(eps1)
    eps2 = tol["eps2"] if eps2 is None else float(eps2)
    results = (
        fixed_nodes_unmoved(arrays),
        free_nodes_balanced(arrays, eps2, over),
        action_equals_reaction(arrays, tolerance),
        contacts_closed(arrays, eps1),
        no_vertex_inside(arrays, eps1),
        surface_crossings(arrays, max_crossings, max_volume),
    )
    return Report(results, tol["length"], eps1, eps2)


def assert_all(state, eps1: float | None = None, eps2: float | None = None, **kwargs) -> Report:
    """:func:`check_all`, raising ``AssertionError`` with the table when a check fails."""
    report = check_all(state, eps1, eps2, **kwargs)
    if not report.ok:
        raise AssertionError("\n" + str(report))
    return report
