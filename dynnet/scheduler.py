"""Sections 2.9, 2.10 and 2.12: the synchronous rounds of the network.

One round, from the committed state at ``t`` (every node computes from the same snapshot; new values
are staged and committed together, so the order nodes are visited in never matters):

1. ``chi4``: every node records its neighbours' ``(chi1, chi2)``;
2. output functions: internal signals, then external signals (section 2.11);
3. termination test on this state (section 2.12): stop if it holds;
4. transition: ``chi1(t') = chi1 + Status alpha K_inv (s(v,in) + sum of signals)`` (2.9);
5. collision detection on ``chi1(t')`` gives ``chi2(t+1)`` (2.9);
6. correction: penetrating nodes move part of the way to their corresponding vertices (2.9);
7. ``chi3 += 1`` and commit.

The initial state (2.10) is the correction step applied to the rest positions.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from dynnet import formulas
from dynnet.collision.base import Correspondences, Detector, FunctionDetector
from dynnet.engines.object import ObjectEngine
from dynnet.errors import InputError, require
from dynnet.network import DynamicNetwork

#: correction weight rules (section 2.9): the share of the depth a penetrating node moves
CORRECTIONS = ("stiffness", "half")
#: which nodes the force test of section 2.12 runs over
BALANCE_OVER = ("all", "mobile")


def _engine_classes() -> dict[str, type]:
    engines: dict[str, type] = {"object": ObjectEngine}
    try:
        from dynnet.engines.vectorized import VectorizedEngine
    except ImportError:  # the vectorised engine is optional until it lands
        pass
    else:
        engines["vectorized"] = VectorizedEngine
    return engines


# --- step size (section 2.9) ------------------------------------------------------------------


@dataclass(frozen=True)
class ConstantStep:
    """A constant ``alpha`` (the paper's experiment used 0.1)."""

    alpha: float

    def __post_init__(self):
        require(math.isfinite(self.alpha) and self.alpha > 0, "alpha", self.alpha,
                "the step size must be finite and > 0")  # fmt: skip

    def __call__(self, chi3: int) -> float:
        return float(self.alpha)


@dataclass(frozen=True)
class GammaBetaStep:
    """``alpha = gamma ** (beta * chi3 + 1)`` with ``0 < gamma < 1``, ``0 <= beta <= 1`` (2.9)."""

    gamma: float = 0.1
    beta: float = 0.0

    def __post_init__(self):
        require(math.isfinite(self.gamma) and 0 < self.gamma < 1, "gamma", self.gamma,
                "must satisfy 0 < gamma < 1 (section 2.9)")  # fmt: skip
        require(math.isfinite(self.beta) and 0 <= self.beta <= 1, "beta", self.beta,
                "must satisfy 0 <= beta <= 1 (section 2.9)")  # fmt: skip

    def __call__(self, chi3: int) -> float:
        return formulas.step_size(chi3, self.gamma, self.beta)


# --- results ----------------------------------------------------------------------------------

HISTORY_FIELDS = (
    "max_penetration", "max_force", "max_force_all", "penetrating", "alpha",
    "empty_chi2_divisions",
)  # fmt: skip


@dataclass
class RoundRecord:
    """The measures of one state (section 2.12), and the step taken from it.

    ``max_force`` is over mobile nodes, ``max_force_all`` over all; ``alpha`` is NaN for the
    final state, from which no step was taken.
    """

    round: int
    max_penetration: float
    max_force: float
    max_force_all: float
    penetrating: int
    alpha: float
    empty_chi2_divisions: int


@dataclass
class RunResult:
    """What :func:`run` returns.

    ``status`` is ``"converged"``, ``"max_rounds"`` or ``"diverged"``; ``rounds`` the number of
    rounds (transitions) done; ``history`` one :class:`RoundRecord` per evaluated state
    (``rounds + 1`` of them, the last the final state); ``network`` holds the final state.
    """

    network: DynamicNetwork
    status: str
    rounds: int
    history: list[RoundRecord]
    eps1: float
    eps2: float
    engine: str
    settings: dict = field(default_factory=dict)

    @property
    def converged(self) -> bool:
        return self.status == "converged"

    @property
    def max_penetration(self) -> float:
        return self.history[-1].max_penetration

    @property
    def max_residual_force(self) -> float:
        return self.history[-1].max_force

    def history_arrays(self) -> dict[str, np.ndarray]:
        """The history as one array per field, ``(rounds + 1,)`` each."""
        return {
            name: np.array([getattr(r, name) for r in self.history]) for name in HISTORY_FIELDS
        }

    def __repr__(self) -> str:
        return (
            f"RunResult(status={self.status!r}, rounds={self.rounds}, "
            f"max_penetration={self.max_penetration:.4g}, "
            f"max_residual_force={self.max_residual_force:.4g}, engine={self.engine!r})"
        )


# --- the scheduler ----------------------------------------------------------------------------


def correction_weights(
    network: DynamicNetwork, correspondences: Correspondences, rule: str
) -> np.ndarray:
    """The share of its depth each penetrating vertex moves (section 2.9), one per row.

    ``"stiffness"``: ``k_other / (k_self + k_other)`` (1/2 for equal materials), where ``k_other``
    is the weighted mean ``k`` of the objects of the vertex's corresponding vertices;
    ``"half"``: the paper's 1/2 for every vertex.
    """
    if rule == "half":
        return np.full(len(correspondences), 0.5)
    k = network.k[network.object_index]
    k_other = np.zeros(len(correspondences))
    np.add.at(k_other, correspondences.rows, correspondences.weights * k[correspondences.targets])
    return formulas.correction_weight(k[correspondences.vertices], k_other)


class Scheduler:
    """Runs synchronous rounds of a network with a detector (sections 2.9, 2.10, 2.12).

    Parameters are those of :func:`run`. Call :meth:`initialise` once, then :meth:`step` until it
    returns False, or :meth:`run` for both.
    """

    def __init__(
        self,
        network: DynamicNetwork,
        detector: Detector | Callable,
        *,
        alpha: float | None = None,
        gamma: float = 0.1,
        beta: float = 0.0,
        eps1: float | None = None,
        eps2: float | None = None,
        max_rounds: int = 1000,
        correction: str = "stiffness",
        balance_over: str = "all",
        engine: str = "object",
    ):
        if not isinstance(network, DynamicNetwork):
            raise TypeError(f"network: {type(network).__name__} is not a DynamicNetwork")
        if not callable(detector):
            raise TypeError(f"detector = {detector!r}: must be callable (see dynnet.collision)")
        if not isinstance(detector, Detector) or _takes_one_argument(detector):
            detector = FunctionDetector(detector)
        self.network = network
        self.detector = detector
        self.step_rule = ConstantStep(alpha) if alpha is not None else GammaBetaStep(gamma, beta)
        length = network.mean_edge_length()
        self.eps1 = 0.01 * length if eps1 is None else eps1
        self.eps2 = 1e-3 * float(network.k.min()) * length if eps2 is None else eps2
        for name in ("eps1", "eps2"):
            value = getattr(self, name)
            require(isinstance(value, (int, float)) and math.isfinite(value) and value > 0,
                    name, value, "a termination threshold must be finite and > 0")  # fmt: skip
        require(isinstance(max_rounds, int) and max_rounds >= 0, "max_rounds", max_rounds,
                "must be an int >= 0")  # fmt: skip
        self.max_rounds = max_rounds
        require(correction in CORRECTIONS, "correction", correction, f"one of {CORRECTIONS}")
        require(balance_over in BALANCE_OVER, "balance_over", balance_over,
                f"one of {BALANCE_OVER}")  # fmt: skip
        self.correction = correction
        self.balance_over = balance_over
        engines = _engine_classes()
        require(engine in engines, "engine", engine, f"one of {tuple(engines)}")
        self.engine = engines[engine](network)
        self.history: list[RoundRecord] = []
        self.rounds = 0
        self.status: str | None = None
        positions = network.rest_positions
        self._blow_up = 1e3 * max(float(np.ptp(positions, axis=0).max()), length)

    def detect(self, positions: np.ndarray) -> Correspondences:
        """``Cv`` of ``positions`` from the detector, validated."""
        found = self.detector(np.array(positions, dtype=float), self.network.topology)
        if not isinstance(found, Correspondences):
            raise InputError(
                f"the detector returned {type(found).__name__}; it must return Correspondences "
                "(wrap a plain function in dynnet.FunctionDetector)"
            )
        found.validate(self.network.topology)
        return found

    def _settle(self, chi1_prime: np.ndarray, chi3: int) -> None:
        correspondences = self.detect(chi1_prime)
        weights = correction_weights(self.network, correspondences, self.correction)
        chi1 = self.engine.correct(chi1_prime, correspondences, weights)
        self.engine.commit(chi1, correspondences, chi3)

    def initialise(self) -> None:
        """The initial state of section 2.10: ``chi2(0) = Cv(P)``, the correction applied to
        ``P``, ``chi3(0) = 0``."""
        self._settle(self.network.rest_positions, 0)
        self.history, self.rounds, self.status = [], 0, None

    def step(self) -> bool:
        """Evaluate the current state and, unless it terminates, run one round. False when done."""
        engine = self.engine
        engine.snapshot()
        force, empty = engine.forces()
        depth = engine.depths()
        magnitude = formulas.vector_norm(force)
        mobile = self.network.status == 1
        record = RoundRecord(
            round=self.rounds,
            max_penetration=float(formulas.vector_norm(depth).max(initial=0.0)),
            max_force=float(magnitude[mobile].max(initial=0.0)),
            max_force_all=float(magnitude.max(initial=0.0)),
            penetrating=int(sum(1 for n in self.network.nodes if n.chi2)),
            alpha=math.nan,
            empty_chi2_divisions=int(empty),
        )
        self.history.append(record)
        checked = record.max_force if self.balance_over == "mobile" else record.max_force_all
        if record.max_penetration < self.eps1 and checked < self.eps2:
            self.status = "converged"
            return False
        if not (math.isfinite(checked) and math.isfinite(record.max_penetration)):
            self.status = "diverged"
            return False
        if self.rounds >= self.max_rounds:
            self.status = "max_rounds"
            return False
        chi3 = self.network.node(0).chi3
        record.alpha = self.step_rule(chi3)
        chi1_prime = engine.transition(force, record.alpha)
        excursion = np.abs(chi1_prime - self.network.rest_positions).max(initial=0.0)
        if not (np.isfinite(chi1_prime).all() and excursion < self._blow_up):
            self.status = "diverged"
            return False
        self._settle(chi1_prime, chi3 + 1)
        self.rounds += 1
        return True

    def run(self, callback: Callable[[RoundRecord], None] | None = None) -> RunResult:
        """Initialise, then step until termination; ``callback`` sees every record."""
        self.initialise()
        while True:
            going = self.step()
            if callback is not None:
                callback(self.history[-1])
            if not going:
                break
        return RunResult(
            network=self.network,
            status=self.status,
            rounds=self.rounds,
            history=self.history,
            eps1=self.eps1,
            eps2=self.eps2,
            engine=self.engine.name,
            settings={
                "step": repr(self.step_rule),
                "correction": self.correction,
                "balance_over": self.balance_over,
                "max_rounds": self.max_rounds,
            },
        )


def _takes_one_argument(function: Callable) -> bool:
    """True for a plain ``Cv(positions)`` function (wrapped in FunctionDetector)."""
    import inspect

    try:
        parameters = inspect.signature(function).parameters.values()
    except (TypeError, ValueError):
        return False
    positional = [p for p in parameters if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    return len(positional) == 1


def run(
    network: DynamicNetwork,
    detector: Detector | Callable,
    *,
    alpha: float | None = None,
    gamma: float = 0.1,
    beta: float = 0.0,
    eps1: float | None = None,
    eps2: float | None = None,
    max_rounds: int = 1000,
    correction: str = "stiffness",
    balance_over: str = "all",
    engine: str = "object",
    callback: Callable[[RoundRecord], None] | None = None,
) -> RunResult:
    """Run the dynamic network until it terminates (sections 2.9-2.12).

    Parameters
    ----------
    network : DynamicNetwork
    detector : Detector or callable
        ``detector(positions, topology) -> Correspondences``, or a plain ``Cv(positions) ->
        {vertex: corresponding vertices}`` function (wrapped in :class:`FunctionDetector`).
    alpha : float, optional
        A constant step size. Without it, ``alpha = gamma ** (beta * chi3 + 1)``.
    gamma, beta : float
        The schedule of section 2.9; the defaults give the paper's constant 0.1.
    eps1, eps2 : float, optional
        Termination thresholds on the depth and the force (section 2.12); by default 1 % of the
        mean internal edge length and ``1e-3 * min(k) * mean edge length``.
    max_rounds : int
        The limit on ``chi3`` the paper mentions (section 2.12).
    correction : {"stiffness", "half"}
        The share of the depth moved: ``k_other / (k_self + k_other)`` or always 1/2 (2.9).
    balance_over : {"all", "mobile"}
        The force test over all nodes (the paper) or mobile ones only.
    engine : {"object", "vectorized"}
    callback : callable, optional
        Called with each :class:`RoundRecord` (progress reporting).

    The final state is in ``network`` (``network.node(i)``) and ``result.network``.
    """
    scheduler = Scheduler(
        network, detector, alpha=alpha, gamma=gamma, beta=beta, eps1=eps1, eps2=eps2,
        max_rounds=max_rounds, correction=correction, balance_over=balance_over, engine=engine,
    )  # fmt: skip
    return scheduler.run(callback)
