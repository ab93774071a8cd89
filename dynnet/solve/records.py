"""What a run returns (sections 2.12 and after): one :class:`RoundRecord` per evaluated state and
the :class:`RunResult`, with the statuses a run can end in.

Below every solver: the round scheduler (:mod:`dynnet.solve.scheduler`), the direct solver
(:mod:`dynnet.solve.direct`) and :func:`dynnet.run` (:mod:`dynnet.solve.runner`) all return these
types, and none of them imports another for it. ``dynnet.solve.scheduler`` re-exports every name.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from dynnet import vocabulary
from dynnet.certificate import Certificate
from dynnet.inspection import Inspectable, fields, history_table
from dynnet.network import DynamicNetwork

#: How a run can end (:attr:`RunResult.status`), defined in :mod:`dynnet.vocabulary`.
STATUSES = vocabulary.STATUSES

#: Rounds without a 1 % improvement of the best residual after which a run is "stalled".
STALL_ROUNDS = 200

HISTORY_FIELDS = (
    "max_penetration", "max_force", "max_force_all", "penetrating", "contacts", "alpha",
    "empty_chi2_divisions",
)  # fmt: skip


@dataclass
class RoundRecord(Inspectable):
    """The measures of one state (section 2.12), and the step taken from it.

    ``max_penetration`` is the deepest vertex (measured as the mode says: before or after the
    correction); ``max_force`` is over mobile nodes, ``max_force_all`` over all; ``penetrating``
    counts vertices deeper than ``eps1`` inside another object, ``contacts`` vertices in
    contact (a non-empty ``chi2``; the words of :mod:`dynnet.vocabulary`);
    ``alpha`` is NaN for the final state, from which no step was taken.
    """

    round: int
    max_penetration: float
    max_force: float
    max_force_all: float
    penetrating: int
    contacts: int
    alpha: float
    empty_chi2_divisions: int

    def _tables(self):
        return [fields(f"round {self.round}", [(name, getattr(self, name))
                                               for name in HISTORY_FIELDS])]  # fmt: skip


@dataclass
class RunResult(Inspectable):
    """What :func:`run` returns.

    ``status`` is one of :data:`STATUSES`: ``"converged"`` (the termination test of section
    2.12 held *and* the :class:`~dynnet.certificate.Certificate` passed), ``"uncertified"`` (the
    termination test held but the certificate failed: ``certificate.summary()`` says where),
    ``"stalled"`` (the residual stopped falling), ``"max_rounds"`` or ``"diverged"``; ``rounds``
    the number of rounds (transitions) done; ``history`` one :class:`RoundRecord` per evaluated
    state (``rounds + 1`` of them, the last the final state); ``network`` holds the final state;
    ``settings`` the mode, options and step rule used; ``certificate`` the judge's verdict on the
    final state.
    """

    network: DynamicNetwork
    status: str
    rounds: int
    history: list[RoundRecord]
    eps1: float
    eps2: float
    engine: str
    settings: dict = field(default_factory=dict)
    #: the :class:`dynnet.files.trace.Trace` recorded, if one was passed to :func:`run`
    trace: object = None
    #: the :class:`~dynnet.certificate.Certificate` of the final state
    certificate: Certificate | None = None
    #: setups that are probably wrong (:mod:`dynnet.solve.diagnostics`), one sentence each
    warnings: list[str] = field(default_factory=list)
    #: the contacts beyond one per vertex in the final state (a vertex in a crease,
    #: :mod:`dynnet.contact.creases`), as the ``extra_contact_*`` arrays of ``state.npz``
    extra_contacts: dict = field(default_factory=dict)
    #: per node, the final state's depth as the termination test measured it (0 out of contact):
    #: the one depth every output shows (docs/vocabulary.md)
    depth: np.ndarray | None = None

    @property
    def converged(self) -> bool:
        return self.status == "converged"

    @property
    def max_penetration(self) -> float:
        return self.history[-1].max_penetration

    @property
    def max_residual_force(self) -> float:
        return self.history[-1].max_force

    @property
    def mode(self) -> str:
        return self.settings.get("mode", "paper")

    @property
    def options(self) -> dict:
        return self.settings.get("options", {})

    def history_arrays(self) -> dict[str, np.ndarray]:
        """The history as one array per field, ``(rounds + 1,)`` each."""
        return {name: np.array([getattr(r, name) for r in self.history]) for name in HISTORY_FIELDS}

    def _tables(self):
        summary = fields("RunResult", [
            ("status", self.status), ("rounds", self.rounds), ("engine", self.engine),
            ("mode", self.mode), ("max penetration", self.max_penetration),
            ("max residual force", self.max_residual_force), ("eps1", self.eps1),
            ("eps2", self.eps2), ("network", repr(self.network)),
            ("certificate", None if self.certificate is None else self.certificate.summary()),
        ])  # fmt: skip
        history = self.history_arrays()
        history["round"] = [r.round for r in self.history]
        return [summary, history_table(history)]

    def __repr__(self) -> str:
        return (
            f"RunResult(status={self.status!r}, rounds={self.rounds}, "
            f"max_penetration={self.max_penetration:.4g}, "
            f"max_residual_force={self.max_residual_force:.4g}, engine={self.engine!r})"
        )
