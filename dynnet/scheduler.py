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
is listed in :mod:`dynnet.modes`; the engines (who computes the per-node and per-edge steps) are in
:mod:`dynnet.engines`.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import math
import typing
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from dynnet import diagnostics, formulas, vocabulary
from dynnet.certificate import Certificate, certify
from dynnet.collision.base import Correspondences, Detector, FunctionDetector
from dynnet.collision.detectors import NearestVertexDetector
from dynnet.collision.surface import SurfacePointDetector
from dynnet.contact import CONTACT_MODELS
from dynnet.engines import ENGINE_NAMES, ROUND_ENGINES
from dynnet.errors import InputError, InputTypeError, require
from dynnet.inspection import Inspectable, fields, history_table
from dynnet.modes import resolve
from dynnet.network import DynamicNetwork
from dynnet.stability import Spectrum, spectrum


class StabilityWarning(UserWarning):
    """A constant step size above the network's stability limit (it will diverge)."""


def _engine_classes() -> dict[str, type]:
    return {name: getattr(importlib.import_module(module), cls)
            for name, (module, cls) in ROUND_ENGINES.items()}  # fmt: skip


def engine_names() -> tuple[str, ...]:
    """What :func:`run`'s ``engine`` takes: the round engines, "direct" (no rounds: the
    equilibrium solved directly, :func:`dynnet.direct.solve_equilibrium`) and "auto" (one of
    them, chosen by :func:`dynnet.direct.choose_engine`)."""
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


# --- results ----------------------------------------------------------------------------------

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
    #: the :class:`dynnet.trace.Trace` recorded, if one was passed to :func:`run`
    trace: object = None
    #: the :class:`~dynnet.certificate.Certificate` of the final state
    certificate: Certificate | None = None
    #: setups that are probably wrong (:mod:`dynnet.diagnostics`), one sentence each
    warnings: list[str] = field(default_factory=list)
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


# --- measures shared by every engine -----------------------------------------------------------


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


def penetrations(positions: np.ndarray, correspondences: Correspondences) -> np.ndarray:
    """The penetration of every row's vertex at ``positions`` (:func:`formulas.penetration`)."""
    if not len(correspondences):
        return np.zeros(0)
    targets, weights = correspondences.padded()
    depth = formulas.penetration_depth(
        positions[correspondences.vertices],
        formulas.correspondence_target(positions, targets, weights),
    )
    return formulas.penetration(depth, correspondences.normals)


def node_depths(n: int, correspondences: Correspondences, depth: np.ndarray) -> np.ndarray:
    """The depth of every row of ``correspondences`` on its vertex, 0 on the other nodes,
    ``(n,)``."""
    out = np.zeros(n)
    out[correspondences.vertices] = depth
    return out


def held_nodes(network: DynamicNetwork, correspondences: Correspondences) -> np.ndarray:
    """Nodes that something outside the network holds: fixed nodes, and every node that shares a
    contact with a fixed node (pressed against a fixed body)."""
    held = network.status == 0
    if len(correspondences):
        vertex = correspondences.vertices[correspondences.rows]
        touching = held[vertex] | held[correspondences.targets]
        held = held.copy()
        held[vertex[touching]] = True
        held[correspondences.targets[touching]] = True
    return held


def internal_weights(network: DynamicNetwork, rule: str) -> np.ndarray:
    """The factor of every internal edge: the paper's ``(1/2)^(Status Status)`` or 1 ("newton")."""
    i, j = network.internal_edges.T
    if rule == "newton":
        return np.ones(len(i))
    return np.asarray(formulas.internal_weight(network.status[i], network.status[j]), dtype=float)


def final_state(
    network: DynamicNetwork,
    positions: np.ndarray,
    correspondences: Correspondences,
    contact_forces: np.ndarray | None,
    weights: np.ndarray,
) -> dict[str, np.ndarray]:
    """The arrays the certificate judges (``state.npz``'s names) for a final state given by an
    engine: positions, correspondences, contact forces (None for a model without them) and the
    internal edges' weights the engine used."""
    net = network
    state = {
        "rest_positions": net.rest_positions,
        "positions": np.asarray(positions, dtype=float),
        "status": net.status,
        "object_index": net.object_index,
        "object_names": np.asarray(net.names, dtype=str),
        "k": net.k,
        "h": net.h,
        "internal_edges": net.internal_edges,
        "internal_weights": np.asarray(weights, dtype=float),
        "external_input": net.external_input,
        "faces": np.zeros((0, 3), np.int64) if net.faces is None else net.faces,
        "face_object": np.zeros(0, np.int64) if net.face_object is None else net.face_object,
        "correspondences": correspondences.pairs(),
        "correspondence_weights": np.asarray(correspondences.weights, dtype=float),
    }
    if contact_forces is not None and correspondences.on_surface:
        state["contact_vertices"] = correspondences.vertices
        state["contact_forces"] = np.asarray(contact_forces, dtype=float)
        state["contact_normals"] = np.asarray(correspondences.normals, dtype=float).reshape(-1, 3)
    return state


def refuse_unresolvable(
    network: DynamicNetwork, correspondences: Correspondences, eps1: float
) -> None:
    """Raise :class:`~dynnet.errors.InputError` at once for a scene no round can resolve.

    Decided on the detector's surface correspondences (their signed gaps say what is inside;
    vertex correspondences carry no sign, and nothing is refused on them):

    * a vertex deeper than ``eps1`` inside another object where it and every node it corresponds
      to are fixed (``Status = 0``): nothing that could move is involved;
    * an object every surface vertex of which lies inside one other object: a body wholly
      enclosed is not pushed out by contacts (they pull its whole surface to the other's).
    """
    if not len(correspondences) or not correspondences.on_surface:
        return
    names = network.names
    gaps = np.asarray(correspondences.gaps)
    vertex = correspondences.vertices
    fixed = network.status == 0
    all_fixed = fixed[vertex].copy()
    np.logical_and.at(all_fixed, correspondences.rows, fixed[correspondences.targets])
    stuck = np.flatnonzero(all_fixed & (gaps < -eps1))
    host = network.object_index[correspondences.targets.reshape(len(vertex), -1)[:, 0]]
    if len(stuck):
        worst = stuck[np.argmin(gaps[stuck])]
        v = int(vertex[worst])
        raise InputError(
            f"objects {names[network.object_index[v]]!r} and {names[host[worst]]!r} overlap "
            f"where both are fixed ({len(stuck)} vertices, vertex {v} {-gaps[worst]:.4g} deep): "
            "fixed nodes never move, so no round can resolve it; free the nodes near the "
            "contact (fixed = ...) or move the objects apart"
        )
    surface = network.topology.surface
    inside = gaps < 0
    for b, name in enumerate(names):
        own = int(np.count_nonzero(surface & (network.object_index == b)))
        rows = np.flatnonzero(inside & (network.object_index[vertex] == b))
        hosts = np.unique(host[rows])
        if own and len(rows) == own and len(hosts) == 1:
            raise InputError(
                f"object {name!r} lies wholly inside object {names[int(hosts[0])]!r} (all "
                f"{own} of its surface vertices are inside): contact forces cannot push a "
                "body out through a surface it does not touch; move it so that the surfaces "
                "cross"
            )


def judge(state: dict, eps1: float, eps2: float, status: str | None) -> Certificate:
    """The certificate of a final state (:func:`dynnet.certificate.certify`); a diverged run's
    geometry is not tested (its meshes are torn apart)."""
    skip = "the run diverged" if status == "diverged" else None
    return certify(state, eps1, eps2, skip_geometry=skip)


def stall_merit(record: RoundRecord, eps1: float, eps2: float, over: str) -> float:
    """How far a state is from termination: the larger of penetration / eps1 and force / eps2."""
    force = record.max_force_all if over == "all" else record.max_force
    return max(record.max_penetration / eps1, force / eps2)


# --- the scheduler ----------------------------------------------------------------------------


def _default_detector(options: dict, length: float):
    if options["correspondence"] == "surface":
        return SurfacePointDetector(
            band=(options["band"] + options["margin"]) * length,
            hysteresis=options["hysteresis"] * length,
        )
    return NearestVertexDetector()


def _check_callback(callback) -> None:
    require(callback is None or callable(callback), "callback", callback,
            "must be None or a function of one RoundRecord")  # fmt: skip


def _takes_one_argument(function: Callable) -> bool:
    """True for a plain ``Cv(positions)`` function (wrapped in FunctionDetector)."""
    try:
        parameters = inspect.signature(function).parameters.values()
    except (TypeError, ValueError):
        return False
    positional = [p for p in parameters if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)
                  and p.default is p.empty]  # fmt: skip
    return len(positional) == 1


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
        if detector is None:
            detector = _default_detector(opts, length)
        elif not callable(detector):
            raise InputTypeError(
                f"detector = {detector!r}: must be callable (see dynnet.collision)"
            )
        elif _takes_one_argument(detector):
            detector = FunctionDetector(detector)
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
        #: a :class:`dynnet.trace.Trace` recording every evaluated state, or None
        self.trace = trace
        engines = _engine_classes()
        require(engine in engines, "engine", engine, f"one of {tuple(engines)}")
        model_class = CONTACT_MODELS[opts["contact"]]
        self.model = (
            model_class(split=opts["split"], correction=opts["correction"])
            if opts["contact"] == "transmitted" else model_class(margin=opts["margin"] * length)
        )  # fmt: skip
        weights = internal_weights(network, opts["internal_weights"])
        self._weights = weights
        self.engine = engines[engine](network, self.model, weights)
        self._spectrum = None
        self.momentum = self._momentum(weights)
        self.step_rule = self._step_rule(alpha, gamma, beta, weights)
        self.history: list[RoundRecord] = []
        self.rounds = 0
        self.status: str | None = None
        #: the judge's verdict on the final state, set by :meth:`finish`
        self.certificate: Certificate | None = None
        #: the setup warnings issued (:mod:`dynnet.diagnostics`)
        self.warnings: list[str] = []
        self._best = (math.inf, 0)  # the best stall merit and the round it was reached
        self._detected = np.zeros(0)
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
            "momentum": self.momentum,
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
        ``after_contact_forces``, ``after_depth``)."""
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
        self.status = self.verdict(record, magnitude)
        if capture is not None:
            capture["verdict"] = self.status
        if self.status is not None:
            return False
        chi3 = self.rounds
        record.alpha = self.step_rule(chi3, self.history)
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
        state = final_state(self.network, engine.positions(), engine.correspondences, forces,
                            self._weights)  # fmt: skip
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
        :mod:`dynnet.checkpoint`): the round counter and status, the history, the step rule's and
        the momentum's values, and in ``"arrays"`` the committed ``chi1``, last round's ``chi1``
        (momentum), ``chi2`` with its triangles, normals and gaps, the contact forces and the
        depths detected. ``chi3`` is the round counter; ``chi4`` is rebuilt by every round.
        """
        engine = self.engine
        arrays = {
            "chi1": engine.positions(),
            "chi1_previous": self._previous_positions(),
            "contact_forces": np.array(engine.contact_forces, dtype=float),
            "detected": np.array(self._detected, dtype=float),
        }
        for name in ("vertices", "offsets", "targets", "weights", "faces", "normals", "gaps"):
            value = getattr(engine.correspondences, name)
            if value is not None:
                arrays[f"chi2_{name}"] = np.array(value)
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
        )

    def run(self, callback: Callable[[RoundRecord], None] | None = None) -> RunResult:
        """Initialise, then step until termination; ``callback`` sees every record.

        Engines that keep arrays write the network's nodes once, at the end, not every round.
        """
        _check_callback(callback)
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


def run(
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
    callback: Callable[[RoundRecord], None] | None = None,
    trace=None,
    stall_rounds: int | None = STALL_ROUNDS,
) -> RunResult:
    """Run the dynamic network until it terminates (sections 2.9-2.12), then certify the result.

    Parameters
    ----------
    network : DynamicNetwork
    detector : Detector or callable, optional
        ``detector(positions, topology) -> Correspondences``, or a plain ``Cv(positions) ->
        {vertex: corresponding vertices}`` function (wrapped in :class:`FunctionDetector`).
        Default: the mode's (closest surface points with a contact band for "converging",
        nearest penetrating vertices for "paper").
    mode : {"converging", "paper"}
        The literal formalism, or the formulation that converges (:mod:`dynnet.modes`).
    options : mapping, optional
        Individual options overriding the mode's (see :data:`dynnet.modes.OPTIONS`).
    alpha : float, optional
        A constant step size. Without it: the paper's ``gamma ** (beta * chi3 + 1)`` in mode
        "paper", a step from the network's spectrum in mode "converging".
    gamma, beta : float
        The schedule of section 2.9; the defaults give the paper's constant 0.1.
    eps1, eps2 : float, optional
        Termination thresholds on the penetration and the force (section 2.12); by default 1 %
        of the mean internal edge length and ``1e-3 * min(k) * mean edge length``.
    max_rounds : int
        The limit on ``chi3`` the paper mentions (section 2.12).
    engine : {"object", "vectorized", "direct", "auto"}
        Node-by-node over the graph (inspectable), or whole arrays (fast); same results. Or the
        equilibrium solved directly (a sparse factorisation with an active set of contacts). Or
        "auto": the direct solver where it applies and was measured faster, else the vectorised
        rounds (:func:`dynnet.direct.choose_engine`); ``result.engine`` is the one that ran and
        ``result.settings["engine_choice"]`` says why.
    callback : callable, optional
        Called with each :class:`RoundRecord` (progress reporting).
    trace : dynnet.trace.Trace, optional
        Records the state of chosen nodes every round (``result.trace``); not with "direct".
    stall_rounds : int or None
        End as ``"stalled"`` when the residual (the larger of penetration / eps1 and force /
        eps2) has not fallen by 1 % below its best for this many rounds (None: never).

    Returns
    -------
    RunResult
        ``status`` ``"converged"`` only when the termination test held and the certificate
        (:func:`dynnet.certificate.certify`, ``result.certificate``) passed; ``"uncertified"``
        when the first held and the second did not.

    Raises
    ------
    InputError
        For a scene no round can resolve (:func:`refuse_unresolvable`): fixed nodes overlapping
        fixed nodes, or a body wholly inside another.

    Notes
    -----
    The final state is in ``network`` (``network.node(i)``) and ``result.network``.
    ``engine="direct"`` solves the converging mode's equilibrium directly instead of running
    rounds (:func:`dynnet.direct.solve_equilibrium`; ``alpha``, ``gamma``, ``beta`` do not apply).
    """
    _check_callback(callback)
    if engine == "auto":
        from dynnet.direct import choose_engine

        needs = "a trace" if trace is not None else None
        if alpha is not None:
            needs = "a step size (alpha)"
        choice = choose_engine(network, detector, mode=mode, options=options, rounds_for=needs)
        arguments = dict(mode=mode, options=options, alpha=alpha, gamma=gamma, beta=beta,
                         eps1=eps1, eps2=eps2, max_rounds=max_rounds, callback=callback,
                         trace=trace, stall_rounds=stall_rounds)  # fmt: skip
        result = run(network, detector, engine=choice.engine, **arguments)
        if choice.engine == "direct" and not result.converged:
            choice = choice.fallen_back(result)
            result = run(network, detector, engine=choice.engine, **arguments)
        result.settings["engine_choice"] = choice.as_dict()
        return result
    if engine == "direct":
        from dynnet.direct import solve_equilibrium

        require(isinstance(max_rounds, int) and not isinstance(max_rounds, bool)
                and max_rounds >= 0, "max_rounds", max_rounds, "must be an int >= 0")  # fmt: skip

        require(mode == "converging", "mode", mode,
                "engine='direct' solves the converging mode's equilibrium")  # fmt: skip
        require(trace is None, "trace", trace, "engine='direct' runs no rounds to trace")
        return solve_equilibrium(network, detector, options=options, eps1=eps1, eps2=eps2,
                                 max_iterations=max(1, max_rounds), callback=callback)  # fmt: skip
    scheduler = Scheduler(
        network, detector, mode=mode, options=options, alpha=alpha, gamma=gamma, beta=beta,
        eps1=eps1, eps2=eps2, max_rounds=max_rounds, engine=engine, trace=trace,
        stall_rounds=stall_rounds,
    )  # fmt: skip
    return scheduler.run(callback)
