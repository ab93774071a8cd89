"""Sections 2.9, 2.10 and 2.12: the synchronous rounds of the network.

One round, from the committed state at ``t`` (every node computes from the same snapshot; new values
are staged and committed together, so the order nodes are visited in never matters):

1. ``chi4``: every node records its neighbours' state;
2. output functions: internal signals, then external signals (section 2.11);
3. termination test on this state (section 2.12): stop if it holds;
4. transition: ``chi1(t') = chi1 + Status alpha K_inv (s(v,in) + sum of signals)`` (2.9), plus
   momentum if the mode asks for it;
5. collision detection on ``chi1(t')`` gives ``chi2(t+1)`` (2.9);
6. correction by the contact model: the paper moves penetrating nodes part of the way to their
   corresponding vertices (2.9); the converging mode updates the contact forces;
7. ``chi3 += 1`` and commit.

The initial state (2.10) is the correction step applied to the rest positions. What a mode changes
is listed in :mod:`dynnet.solve.modes`; the engines (who computes the per-node and per-edge steps)
are in
:mod:`dynnet.solve.engines`.
"""

from __future__ import annotations

import dataclasses
import importlib
import math
import typing
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

import dynnet
from dynnet import formulas
from dynnet.certificate import Certificate
from dynnet.collision.base import Correspondences, Detector
from dynnet.contact import CONTACT_MODELS
from dynnet.contact.transmitted import correction_weights
from dynnet.errors import InputError, InputTypeError, require
from dynnet.network import DynamicNetwork
from dynnet.solve import diagnostics
from dynnet.solve.engines import ENGINE_NAMES, MULTILEVEL_ENGINE, ROUND_ENGINES
from dynnet.solve.measures import (
    as_detector,
    check_callback,
    extra_contact_arrays,
    final_state,
    held_nodes,
    internal_weights,
    judge,
    node_depths,
    penetrations,
    refuse_unresolvable,
    stall_merit,
)
from dynnet.solve.modes import resolve
from dynnet.solve.records import HISTORY_FIELDS, STALL_ROUNDS, STATUSES, RoundRecord, RunResult
from dynnet.solve.stability import Spectrum, spectrum


class StabilityWarning(UserWarning):
    """A constant step size above the network's stability limit (it will diverge)."""


def _engine_classes() -> dict[str, type]:
    return {name: getattr(importlib.import_module(module), cls)
            for name, (module, cls) in ROUND_ENGINES.items()}  # fmt: skip


def engine_names() -> tuple[str, ...]:
    """What :func:`run`'s ``engine`` takes: the round engines, "direct" (no rounds: the
    equilibrium solved directly, :func:`dynnet.solve.direct.solve_equilibrium`) and "auto" (one of
    them, chosen by :func:`dynnet.solve.direct.choose_engine`)."""
    return ENGINE_NAMES


# --- step size (section 2.9 and section 4's future work) --------------------------------------


@dataclass
class ConstantStep:
    """A constant ``alpha`` (the paper's experiment used 0.1)."""

    alpha: float

    def __post_init__(self):
        require(isinstance(self.alpha, (int, float)) and math.isfinite(self.alpha)
                and self.alpha > 0, "alpha", self.alpha,
                "the step size must be finite and > 0")  # fmt: skip

    def __call__(self, chi3: int, history: list) -> float:
        return float(self.alpha)


@dataclass
class GammaBetaStep:
    """``alpha = gamma ** (beta * chi3 + 1)`` with ``0 < gamma < 1``, ``0 <= beta <= 1`` (2.9)."""

    gamma: float = 0.1
    beta: float = 0.0

    def __post_init__(self):
        require(isinstance(self.gamma, (int, float)) and math.isfinite(self.gamma)
                and 0 < self.gamma < 1, "gamma", self.gamma,
                "must satisfy 0 < gamma < 1 (section 2.9)")  # fmt: skip
        require(isinstance(self.beta, (int, float)) and math.isfinite(self.beta)
                and 0 <= self.beta <= 1, "beta", self.beta,
                "must satisfy 0 <= beta <= 1 (section 2.9)")  # fmt: skip

    def __call__(self, chi3: int, history: list) -> float:
        return formulas.step_size(chi3, self.gamma, self.beta)


@dataclass
class AdaptiveStep:
    """The paper's future work (section 4): ``alpha`` grows by ``grow`` each round up to
    ``maximum`` and shrinks by ``shrink`` when positive feedback starts: the largest mobile force
    rising by more than ``tolerance`` for two rounds in a row (a single rise is usually a contact
    switching, not feedback). It never goes below ``minimum``: with contact forces a smaller step
    is not safer (the contact correction does not scale with ``alpha``)."""

    alpha: float
    maximum: float
    grow: float = 1.1
    shrink: float = 0.5
    tolerance: float = 1.02
    minimum: float = 1e-6

    def __call__(self, chi3: int, history: list) -> float:
        if len(history) >= 3:
            a, b, c = (r.max_force for r in history[-3:])
            rising = b > self.tolerance * a and c > self.tolerance * b
            factor = self.shrink if rising else self.grow
            self.alpha = min(self.maximum, max(self.minimum, self.alpha * factor))
        return self.alpha


# --- results and the measures every solver shares (re-exported: dynnet.solve.scheduler.X keeps
# working)

__all__ = [
    "DAMP_ROUNDS", "HISTORY_FIELDS", "STALL_ROUNDS", "STATUSES", "AdaptiveStep", "ConstantStep",
    "GammaBetaStep", "RoundRecord", "RunResult", "Scheduler", "StabilityWarning",
    "correction_weights", "engine_names", "extra_contact_arrays", "final_state", "held_nodes",
    "internal_weights", "judge", "node_depths", "penetrations", "refuse_unresolvable",
    "stall_merit",
]  # fmt: skip

#: Rounds without a 1 % improvement of the best residual after which the heavy-ball momentum is
#: halved (and again after as many more rounds without one): momentum can hold an iteration whose
#: contacts switch in a limit cycle that a smaller one leaves (the idea of adaptive restart,
#: O'Donoghue and Candes 2015); the step is scaled by ``(1 + mu) / (1 + mu0)`` with it, as the
#: stability limit ``2 (1 + mu) / lambda_max`` is. A run that keeps improving never meets it.
DAMP_ROUNDS = 50


def __getattr__(name: str):
    """``dynnet.solve.scheduler.run``: :func:`dynnet.run` moved to :mod:`dynnet.solve.runner` (it
    picks the rounds or the direct solver, so it sits above both); the old path keeps working as
    the public name itself, which the package imports by name on first use (``dynnet.__getattr__``),
    so this module imports nothing above it."""
    if name == "run":
        return dynnet.run
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


# --- the scheduler ----------------------------------------------------------------------------


class Scheduler:
    """Runs synchronous rounds of a network with a detector (sections 2.9, 2.10, 2.12).

    Parameters are those of :func:`run`. Call :meth:`initialise` once, then :meth:`step` until it
    returns False, or :meth:`run` for both.
    """

    def __init__(
        self,
        network: DynamicNetwork,
        detector: Detector | Callable | None = None,
        *,
        mode: str = "converging",
        options: Mapping | None = None,
        alpha: float | None = None,
        gamma: float = 0.1,
        beta: float = 0.0,
        eps1: float | None = None,
        eps2: float | None = None,
        max_rounds: int = 1000,
        engine: str = "object",
        trace=None,
        stall_rounds: int | None = STALL_ROUNDS,
    ):
        if not isinstance(network, DynamicNetwork):
            raise InputTypeError(f"network: {type(network).__name__} is not a DynamicNetwork")
        self.mode = mode
        self.options = resolve(mode, options)
        opts = self.options
        length = network.mean_edge_length()
        detector = as_detector(detector, opts, length)
        self.network = network
        self.detector = detector
        self.eps1 = 0.01 * length if eps1 is None else eps1
        self.eps2 = 1e-3 * float(network.k.min()) * length if eps2 is None else eps2
        for name in ("eps1", "eps2"):
            value = getattr(self, name)
            require(isinstance(value, (int, float)) and math.isfinite(value) and value > 0,
                    name, value, "a termination threshold must be finite and > 0")  # fmt: skip
        require(isinstance(max_rounds, int) and not isinstance(max_rounds, bool)
                and max_rounds >= 0, "max_rounds", max_rounds, "must be an int >= 0")  # fmt: skip
        self.max_rounds = max_rounds
        require(stall_rounds is None or (isinstance(stall_rounds, int)
                and not isinstance(stall_rounds, bool) and stall_rounds >= 1), "stall_rounds",
                stall_rounds, "must be None (never stall) or an int >= 1")  # fmt: skip
        self.stall_rounds = stall_rounds
        GammaBetaStep(gamma, beta)  # section 2.9's ranges hold whichever step rule is used
        self._step_arguments = {"alpha": alpha, "gamma": gamma, "beta": beta}
        #: a :class:`dynnet.files.trace.Trace` recording every evaluated state, or None
        self.trace = trace
        engines = _engine_classes()
        require(engine in engines, "engine", engine, f"one of {tuple(engines)}")
        model_class = CONTACT_MODELS[opts["contact"]]
        self.model = (
            model_class(split=opts["split"], correction=opts["correction"])
            if opts["contact"] == "transmitted"
            else model_class(margin=opts["margin"] * length,
                             creases=(opts["band"] + opts["margin"]) * length)
        )  # fmt: skip
        weights = internal_weights(network, opts["internal_weights"])
        self._weights = weights
        if opts["levels"] > 1:
            require(engine == "vectorized", "engine", engine,
                    "options.levels > 1 (the multilevel rounds) runs on the vectorised engine "
                    "only: use engine='vectorized'")  # fmt: skip
            multilevel = importlib.import_module(MULTILEVEL_ENGINE[0])
            engine_class = getattr(multilevel, MULTILEVEL_ENGINE[1])
            self.engine = engine_class(network, self.model, weights, levels=opts["levels"])
            if self.engine.coarse and "momentum" not in (options or {}):
                self.options["momentum"] = multilevel.MOMENTUM
            if self.engine.coarse and "anderson" not in (options or {}):
                self.options["anderson"] = multilevel.ANDERSON
            memory = self.options["anderson"]
            self.engine.anderson = 0 if memory == "off" else memory
        else:
            self.engine = engines[engine](network, self.model, weights)
        self._spectrum = None
        self.momentum = self._momentum(weights)
        self._momentum0 = self.momentum  # the mode's; halved on stagnation (DAMP_ROUNDS)
        self._damped = 0  # the round the momentum was last halved
        self.step_rule = self._step_rule(alpha, gamma, beta, weights)
        self.history: list[RoundRecord] = []
        self.rounds = 0
        self.status: str | None = None
        #: the judge's verdict on the final state, set by :meth:`finish`
        self.certificate: Certificate | None = None
        #: the setup warnings issued (:mod:`dynnet.solve.diagnostics`)
        self.warnings: list[str] = []
        self._best = (math.inf, 0)  # the best stall merit and the round it was reached
        self._detected = np.zeros(0)
        self.extra_contacts: dict = {}
        positions = network.rest_positions
        self._blow_up = 1e3 * max(float(np.ptp(positions, axis=0).max()), length)

    def _spectrum_of(self, weights):
        if self._spectrum is None:
            self._spectrum = spectrum(self.network, weights,
                                      smallest=self.options["momentum"] == "auto")  # fmt: skip
        return self._spectrum

    def _momentum(self, weights) -> float:
        mu = self.options["momentum"]
        if mu == "auto":
            return self._spectrum_of(weights).heavy_ball_mu
        require(mu < 1.0, "options.momentum", mu, "heavy-ball momentum must be < 1")
        return float(mu)

    def _step_rule(self, alpha, gamma, beta, weights):
        rule = self.options["step"]
        if rule == "schedule":
            return ConstantStep(alpha) if alpha is not None else GammaBetaStep(gamma, beta)
        limit = self._spectrum_of(weights).alpha_limit * (1.0 + self.momentum)
        if alpha is not None:
            step = ConstantStep(alpha)
            if alpha >= limit:
                warnings.warn(
                    f"alpha = {alpha:g} is above this network's stability limit {limit:.4g} "
                    "(2 (1 + momentum) / lambda_max): the rounds will diverge",
                    StabilityWarning, stacklevel=3,
                )  # fmt: skip
            if rule == "auto":
                return step
        start = 0.85 * limit if alpha is None else alpha
        if rule == "auto":
            return ConstantStep(start)
        return AdaptiveStep(alpha=0.5 * start, maximum=0.95 * limit, minimum=0.1 * start)

    def settings(self) -> dict:
        """The mode, options, step rule and momentum in force (written into report.json)."""
        return {
            "mode": self.mode,
            "options": dict(self.options),
            "step": repr(self.step_rule),
            **self._step_arguments,
            "momentum": self._momentum0,
            "max_rounds": self.max_rounds,
            "detector": repr(self.detector),
            "stability_limit": None if self._spectrum is None else self._spectrum.alpha_limit,
            "stall_rounds": self.stall_rounds,
        }

    def detect(self, positions: np.ndarray) -> Correspondences:
        """``Cv`` of ``positions`` from the detector, validated (unless the detector is one of
        dynnet's own, whose output is valid by construction: ``certified = True``)."""
        positions = np.array(positions, dtype=float)
        if getattr(self.detector, "wants_previous", False):
            found = self.detector(positions, self.network.topology,
                                  previous=self.engine.correspondences)  # fmt: skip
        else:
            found = self.detector(positions, self.network.topology)
        if not isinstance(found, Correspondences):
            raise InputError(
                f"the detector returned {type(found).__name__}; it must return Correspondences "
                "(wrap a plain function in dynnet.FunctionDetector)"
            )
        if not getattr(self.detector, "certified", False):
            found.validate(self.network.topology)
        if self.model.needs_surface and not found.on_surface:
            raise InputError(
                f"mode {self.mode!r} uses contact forces along surface normals, but "
                f"{self.detector!r} gives vertex correspondences: use a SurfacePointDetector "
                "(the default detector), or mode='paper'"
            )
        return found

    def _settle(self, chi1_prime: np.ndarray, chi3: int, alpha: float, found=None) -> None:
        correspondences = self.detect(chi1_prime) if found is None else found
        self._detected = penetrations(chi1_prime, correspondences)
        previous = (self.engine.correspondences, self.engine.contact_forces)
        chi1, forces = self.model.correct(self.engine, chi1_prime, correspondences, alpha,
                                          previous)  # fmt: skip
        self.engine.commit(chi1, correspondences, forces, chi3)

    def initialise(self) -> None:
        """The initial state of section 2.10: ``chi2(0) = Cv(P)``, the correction applied to
        ``P``, ``chi3(0) = 0``."""
        self.history, self.rounds, self.status = [], 0, None
        self.certificate, self._best = None, (math.inf, 0)
        self.momentum, self._damped = self._momentum0, 0
        if self.model.name == "force":
            self.model.edges_on = False
        self.engine.reset()
        rest = self.network.rest_positions
        found = self.detect(rest)
        refuse_unresolvable(self.network, found, self.eps1)
        self.warnings = diagnostics.before_run(self.network, found)
        self._settle(rest, 0, self.step_rule(0, []), found)
        if self.trace is not None:
            self.trace.begin(self.network)

    def state_depth(self) -> np.ndarray:
        """The depth of every row of the committed ``chi2``, as the termination test measures it
        (section 2.12): detected at ``chi1(t')`` before the correction (``depth = "before"``) or
        at the corrected positions (``"after"``, the paper)."""
        if self.options["depth"] == "before":
            return self._detected
        return penetrations(self.engine.positions(), self.engine.correspondences)

    def _measure(self, force: np.ndarray, empty: int) -> tuple[RoundRecord, np.ndarray, ...]:
        correspondences = self.engine.correspondences
        depth = self.state_depth()
        magnitude = formulas.vector_norm(force)
        mobile = self.network.status == 1
        return (
            RoundRecord(
                round=self.rounds,
                max_penetration=float(depth.max(initial=0.0)),
                max_force=float(magnitude[mobile].max(initial=0.0)),
                max_force_all=float(magnitude.max(initial=0.0)),
                penetrating=int(np.count_nonzero(depth > self.eps1)),
                contacts=len(correspondences),
                alpha=math.nan,
                empty_chi2_divisions=int(empty),
            ),
            magnitude,
            depth,
        )

    def verdict(self, record: RoundRecord, magnitude: np.ndarray) -> str | None:
        """Section 2.12's test on an evaluated state: "converged", "max_rounds", "diverged", or
        None to go on. ``magnitude`` is ``|force|`` of every node."""
        over = self.options["balance_over"]
        if over == "all":
            checked = record.max_force_all
        elif over == "mobile":
            checked = record.max_force
        else:
            free = ~held_nodes(self.network, self.engine.correspondences)
            checked = float(magnitude[free].max(initial=0.0))
        if not (math.isfinite(checked) and math.isfinite(record.max_penetration)):
            return "diverged"
        if record.max_penetration < self.eps1 and checked < self.eps2:
            return "converged"
        if self.rounds >= self.max_rounds:
            return "max_rounds"
        merit = stall_merit(record, self.eps1, self.eps2, over)
        if merit < 0.99 * self._best[0]:
            self._best = (merit, self.rounds)
        elif self.stall_rounds is not None and self.rounds - self._best[1] >= self.stall_rounds:
            return "stalled"
        return None

    def _start_edges(self, record: RoundRecord) -> bool:
        """The force contact's edge-edge rows join once the vertex rows are done and edges still
        cross (:meth:`dynnet.contact.force.ForceContact.start_edges`); the stall count starts
        again."""
        if self.model.name != "force" or not self.model.start_edges(
            self.network, self.engine.positions(), record.max_penetration, self.eps1
        ):
            return False
        self._best = (math.inf, self.rounds)
        return True

    def blown_up(self, chi1_prime: np.ndarray) -> bool:
        """True when a transition left the finite numbers or went 1000 scene sizes away."""
        excursion = np.abs(chi1_prime - self.network.rest_positions).max(initial=0.0)
        return not (np.isfinite(chi1_prime).all() and excursion < self._blow_up)

    def step(self, capture: dict | None = None) -> bool:
        """Evaluate the current state and, unless it terminates, run one round. False when done.

        ``capture``, a dict, receives what the round computed for every node (the arrays
        :func:`dynnet.explain` reads one node's round from): the state evaluated (``chi1``,
        ``chi1_previous``, ``correspondences``, ``contact_forces``, ``depth`` per row, the total
        ``force`` and the ``record``), the ``verdict``, then ``alpha`` and ``chi1_prime``, then
        the state committed (``after_chi1``, ``after_correspondences``,
        ``after_contact_forces``, ``after_depth``); with contact forces also ``extra`` and
        ``after_extra`` (the crease rows and their forces, :mod:`dynnet.contact.creases`) and
        ``after_rows`` / ``after_change`` (every row the correction moved, and its change)."""
        engine = self.engine
        engine.snapshot()
        force, empty = engine.forces()
        record, magnitude, depth = self._measure(force, empty)
        self.history.append(record)
        if self.trace is not None:
            self.trace.record(record, engine, force, depth)
        if capture is not None:
            capture.update(chi1=engine.positions(), chi1_previous=self._previous_positions(),
                           correspondences=engine.correspondences,
                           contact_forces=engine.contact_forces, depth=depth, force=force,
                           record=record, round=self.rounds)  # fmt: skip
            if self.model.name == "force":  # the crease rows beside the detector's
                capture["extra"] = self.model.crease_state(engine.correspondences)
        self.status = self.verdict(record, magnitude)
        if self.status in ("converged", "stalled") and self._start_edges(record):
            self.status = None  # edges still cross: on with the edge-edge rows
        if capture is not None:
            capture["verdict"] = self.status
        if self.status is not None:
            return False
        chi3 = self.rounds
        if self.momentum > 0 and self.rounds - max(self._best[1], self._damped) >= DAMP_ROUNDS:
            self.momentum, self._damped = 0.5 * self.momentum, self.rounds
        # the stability limit is 2 (1 + mu) / lambda_max: the step shrinks with the momentum
        record.alpha = self.step_rule(chi3, self.history)
        if self.momentum != self._momentum0:
            record.alpha *= (1.0 + self.momentum) / (1.0 + self._momentum0)
        chi1_prime = engine.transition(force, record.alpha, self.momentum)
        if capture is not None:
            capture.update(alpha=record.alpha, chi1_prime=chi1_prime)
        if self.blown_up(chi1_prime):
            self.status = "diverged"
            if capture is not None:
                capture["verdict"] = self.status
            return False
        self._settle(chi1_prime, chi3 + 1, record.alpha)
        self.rounds += 1
        if capture is not None:
            capture.update(after_chi1=engine.positions(),
                           after_correspondences=engine.correspondences,
                           after_contact_forces=engine.contact_forces,
                           after_depth=self.state_depth())  # fmt: skip
            if self.model.name == "force":  # every row the correction moved, and its change
                capture.update(
                    after_rows=self.model.last_rows,
                    after_change=self.model.last_change,
                    after_kept_from=self.model.last_kept_from,
                    after_extra=self.model.crease_state(engine.correspondences),
                )
        return True

    def finish(self) -> None:
        """Bring the network's node objects up to date (engines that keep arrays need it),
        complete the trace with the final state, and judge it: the certificate
        (:mod:`dynnet.certificate`) turns a "converged" that it does not confirm into
        "uncertified"."""
        if self.trace is not None:
            self.trace.finish(self.engine)
        finish = getattr(self.engine, "finish", None)
        if finish is not None:
            finish()
        engine = self.engine
        forces = engine.contact_forces if self.model.name == "force" else None
        extra = None
        if self.model.name == "force":
            extra = self.model.crease_state(engine.correspondences)
        state = final_state(self.network, engine.positions(), engine.correspondences, forces,
                            self._weights, extra)  # fmt: skip
        self.extra_contacts = extra_contact_arrays(state)
        self.certificate = judge(state, self.eps1, self.eps2, self.status)
        if self.status == "converged" and not self.certificate.passed:
            self.status = "uncertified"
        self.warnings += diagnostics.after_run(self.network, state["positions"])

    def _previous_positions(self) -> np.ndarray:
        """``chi1`` one round earlier (the momentum term's), ``(n, 3)``."""
        previous = getattr(self.engine, "chi1_previous", None)
        if previous is None:  # the object engine keeps it on the nodes
            previous = np.array([node.chi1_previous for node in self.network.nodes])
        return np.array(previous, dtype=float).reshape(-1, 3)

    def state(self) -> dict:
        """Everything the next rounds depend on, after a completed round (a checkpoint,
        :mod:`dynnet.files.checkpoint`): the round counter and status, the history, the step rule's
        and the momentum's values, and in ``"arrays"`` the committed ``chi1``, last round's ``chi1``
        (momentum), ``chi2`` with its triangles, normals and gaps, the contact forces and the
        depths detected. ``chi3`` is the round counter; ``chi4`` is rebuilt by every round.
        """
        engine = self.engine
        arrays = {
            "chi1": engine.positions(),
            "chi1_previous": self._previous_positions(),
            "contact_forces": np.array(engine.contact_forces, dtype=float),
            "detected": np.array(self._detected, dtype=float),
            "momentum_halved_at": np.array(self._damped, dtype=np.int64),
        }
        for name in ("vertices", "offsets", "targets", "weights", "faces", "normals", "gaps"):
            value = getattr(engine.correspondences, name)
            if value is not None:
                arrays[f"chi2_{name}"] = np.array(value)
        if self.model.name == "force":  # the rows beyond one per vertex (contact.creases)
            arrays.update(self.model.crease_arrays(engine.correspondences))
        arrays["history_round"] = np.array([r.round for r in self.history], dtype=np.int64)
        for name in HISTORY_FIELDS:
            arrays[f"history_{name}"] = np.array([getattr(r, name) for r in self.history])
        rule = self.step_rule
        return {
            "rounds": self.rounds,
            "status": self.status,
            "momentum": self.momentum,
            "step_rule": {"kind": type(rule).__name__, **dataclasses.asdict(rule)},
            "spectrum": None if self._spectrum is None
            else [self._spectrum.lambda_max, self._spectrum.lambda_min],
            "warnings": list(self.warnings),
            "arrays": arrays,
        }  # fmt: skip

    def restore(self, state: dict) -> None:
        """Continue from ``state`` (from :meth:`state`, on a scheduler built with the same
        network and settings) instead of :meth:`initialise`."""
        arrays = state["arrays"]
        n = self.network.n_nodes
        for name in ("chi1", "chi1_previous"):
            require(arrays[name].shape == (n, 3), f"state.{name}.shape", arrays[name].shape,
                    f"must be ({n}, 3): one row per node of this network")  # fmt: skip
        rule = state["step_rule"]
        require(rule["kind"] == type(self.step_rule).__name__, "state.step_rule", rule["kind"],
                f"this scheduler's step rule is {type(self.step_rule).__name__}")  # fmt: skip
        for name, value in rule.items():
            if name != "kind":
                setattr(self.step_rule, name, value)
        self.momentum = float(state["momentum"])
        self._damped = int(arrays.get("momentum_halved_at", 0))
        if state["spectrum"] is not None:
            self._spectrum = Spectrum(*state["spectrum"])
        self.rounds, self.status = int(state["rounds"]), state["status"]
        self.warnings = list(state.get("warnings", []))
        kinds = typing.get_type_hints(RoundRecord)  # {field: int or float}
        self.history = [
            RoundRecord(**{name: kinds[name](arrays[f"history_{name}"][i]) for name in kinds})
            for i in range(len(arrays["history_round"]))
        ]
        self._detected = np.array(arrays["detected"], dtype=float)
        self._best = (math.inf, 0)
        over = self.options["balance_over"]
        for record in self.history:
            merit = stall_merit(record, self.eps1, self.eps2, over)
            if merit < 0.99 * self._best[0]:
                self._best = (merit, record.round)
        parts = {name[len("chi2_") :]: arrays[name] for name in arrays if name.startswith("chi2_")}
        correspondences = Correspondences(**parts)
        forces = np.array(arrays["contact_forces"], dtype=float)
        # a commit keeps the positions it replaces as chi1_previous: two commits restore both
        for chi1 in (arrays["chi1_previous"], arrays["chi1"]):
            self.engine.commit(np.array(chi1, dtype=float), correspondences, forces, self.rounds)
        if self.model.name == "force":
            self.model.restore_creases(self.engine.correspondences, arrays)
        if self.trace is not None:  # records from the round resumed on
            self.trace.begin(self.network)

    def result(self) -> RunResult:
        """The :class:`RunResult` of the rounds so far."""
        return RunResult(
            network=self.network,
            status=self.status,
            rounds=self.rounds,
            history=self.history,
            eps1=self.eps1,
            eps2=self.eps2,
            engine=self.engine.name,
            settings=self.settings(),
            trace=self.trace,
            certificate=self.certificate,
            warnings=list(self.warnings),
            depth=node_depths(
                self.network.n_nodes, self.engine.correspondences, self.state_depth()
            ),
            extra_contacts=dict(self.extra_contacts),
        )

    def run(self, callback: Callable[[RoundRecord], None] | None = None) -> RunResult:
        """Initialise, then step until termination; ``callback`` sees every record.

        Engines that keep arrays write the network's nodes once, at the end, not every round.
        """
        check_callback(callback)
        if hasattr(self.engine, "live"):
            self.engine.live = False
        self.initialise()
        while True:
            going = self.step()
            if callback is not None:
                callback(self.history[-1])
            if not going:
                break
        self.finish()
        return self.result()
