"""The outcome of one check (:class:`CheckResult`), what every check returns."""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["CheckResult"]


@dataclass(frozen=True)
class CheckResult:
    """The outcome of one check.

    Attributes
    ----------
    name : str
    value : float or None
        The measured figure (the worst one); None when nothing could be measured.
    tolerance : float or None
        The limit ``value`` is compared with; None for a check that only reports.
    ok : bool
    worst : int or None
        The node (or contact vertex) where ``value`` was measured.
    applicable : bool
        False when the check had nothing to check (no fixed nodes, no contact, one side fixed).
    message : str
        One line: what was measured, where.
    details : dict
        Check-specific figures (per pair of objects, counts, examples).
    """

    name: str
    value: float | None
    tolerance: float | None
    ok: bool
    worst: int | None = None
    applicable: bool = True
    message: str = ""
    details: dict = field(default_factory=dict, repr=False, compare=False)

    def raise_if_failed(self) -> CheckResult:
        if not self.ok:
            raise AssertionError(f"{self.name}: {self.message}")
        return self
