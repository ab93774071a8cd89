"""What one round does to one node, with the paper's equations filled in (sections 2.9-2.12).

:func:`explain` takes a state of a run (a :class:`~dynnet.scheduler.Scheduler` between rounds, a
network and the round to replay it to, or a saved results directory) and returns an
:class:`Explanation` of node ``v``'s round from it:

* every incoming signal (section 2.11): internal edges ``c K (d_source - d_v)``, external edges
  (the paper: the source's internal force over ``#chi2``; the converging mode: contact forces
  ``beta lambda n``), and ``s(v,in)`` (2.8), and their sum ``F``;
* the transition (2.9): ``alpha``, ``K_inv F``, ``chi1(t') = chi1 + Status alpha K_inv F``, plus
  the momentum term of the converging mode;
* the correction: the paper's ``w Status (target - chi1(t'))`` with ``w = k_other / (k_self +
  k_other)``, or the converging mode's contact signals of the change of the contact forces;
* ``chi1`` .. ``chi4``, the penetration depth and the contact force before and after.

Every number comes from the functions of :mod:`dynnet.formulas` (the ones the engines call), and
the global steps (collision detection, contact force update) from the run's own scheduler and
contact model, so the explanation's ``after`` is the state the next round starts from (tested
against real runs of both modes and both engines).

Examples
--------
>>> import numpy as np, dynnet
>>> P = np.zeros((5, 3)); P[:, 0] = [0.0, 1.0, 2.0, 1.6, 2.6]
>>> net = dynnet.DynamicNetwork.from_arrays(P, [0, 0, 0, 1, 1], [0, 1, 1, 1, 0],
...     [[0, 1], [1, 2], [3, 4]], [dynnet.Material(1.0), dynnet.Material(2.0)])
>>> Cv = lambda x: {2: [3], 3: [2]} if x[2, 0] > x[3, 0] else {}
>>> e = dynnet.explain(net, 2, round=0, detector=Cv, mode="paper", alpha=0.5)
>>> [(s.kind, s.source, round(float(s.vector[0]), 4)) for s in e.signals]
[('internal', 1, 0.1333), ('external', 3, -0.2667), ('input', None, 0.0)]
>>> e.alpha, e.after.chi1.round(4)
(0.5, array([1.6667, 0.    , 0.    ]))
"""

from __future__ import annotations

import copy
import csv
import json
import os
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from dynnet import formulas
from dynnet.atomic import write_atomically
from dynnet.contact.force import contact_nodes
from dynnet.contact.transmitted import transmission_shares
from dynnet.errors import InputError, require
from dynnet.inspection import Inspectable, Table, fields
from dynnet.inspection import jsonable as _jsonable
from dynnet.network import DynamicNetwork
from dynnet.scheduler import Scheduler, correction_weights, internal_weights

__all__ = ["Explanation", "NodeState", "Signal", "explain", "replay"]


@dataclass(frozen=True, eq=False)
class Signal:
    """One incoming signal: its ``kind`` ("internal", "external", "contact", "input"), its
    ``source`` node (None for ``s(v,in)``), the force ``vector`` on the node and how it was made
    (``detail``)."""

    kind: str
    source: int | None
    vector: np.ndarray
    detail: str


@dataclass(frozen=True, eq=False)
class NodeState:
    """``chi1`` .. ``chi4`` of a node (``chi2`` with weights, ``chi4`` as the neighbours' ids),
    its penetration depth and its contact force ``lambda`` (None without a contact)."""

    chi1: np.ndarray
    chi2: dict[int, float]
    chi3: int
    chi4: tuple[int, ...]
    depth: float
    contact_force: float | None


@dataclass(frozen=True, eq=False)
class Explanation(Inspectable):
    """Node ``node``'s round ``round``: the state before, the signals, the transition, the
    correction, the state after (None when the run terminates on this state: see ``verdict``).

    ``transition_term`` is ``Status alpha K_inv F``; ``momentum_term`` ``mu (chi1 -
    chi1_previous)``; ``correction_term`` ``chi1(t+1) - chi1(t')`` and ``correction_weight`` the
    paper's ``w`` (or, with contact forces, the ``alpha`` of the push);
    ``correction_signals`` the converging mode's contact signals of the force change.
    """

    node: int
    object: int
    status: int
    round: int
    mode: str
    before: NodeState
    signals: tuple[Signal, ...]
    total: np.ndarray
    verdict: str | None
    alpha: float | None = None
    K_inv: np.ndarray | None = None
    K_inv_total: np.ndarray | None = None
    transition_term: np.ndarray | None = None
    momentum: float | None = None
    momentum_term: np.ndarray | None = None
    chi1_prime: np.ndarray | None = None
    correction_weight: float | None = None
    correction_target: np.ndarray | None = None
    correction_signals: tuple[Signal, ...] = ()
    correction_term: np.ndarray | None = None
    after: NodeState | None = None

    def _tables(self) -> list[Table]:
        status = "mobile" if self.status else "fixed"
        head = f"node {self.node} (object {self.object}, {status}), round {self.round}, " \
               f"mode {self.mode!r}"  # fmt: skip
        signals = Table("incoming signals (section 2.11)", ("kind", "source", "signal", "how"),
                        [[s.kind, s.source, s.vector, s.detail] for s in self.signals],
                        [f"F = sum = {_v(self.total)}"])  # fmt: skip
        tables = [fields(head, [("verdict", self.verdict or "go on (a round is run)")]), signals]
        if self.after is not None:
            rows = [
                ("alpha", self.alpha), ("K_inv", self.K_inv.tolist()),
                ("K_inv F", self.K_inv_total),
                ("Status alpha K_inv F", self.transition_term), ("mu", self.momentum),
                ("mu (chi1 - chi1_previous)", self.momentum_term),
                ("chi1(t') = chi1 + the two terms", self.chi1_prime),
            ]  # fmt: skip
            tables.append(fields("transition (section 2.9)", rows))
            rows = [("weight", self.correction_weight), ("target", self.correction_target)]
            rows += [(f"{s.kind} from {s.source}", f"{_v(s.vector)}  ({s.detail})")
                     for s in self.correction_signals]  # fmt: skip
            rows.append(("term: chi1(t+1) - chi1(t')", self.correction_term))
            tables.append(fields("correction", rows))
        after = self.after
        state = [
            ["chi1", self.before.chi1, after and after.chi1],
            ["chi2", _chi2(self.before.chi2), after and _chi2(after.chi2)],
            ["chi3", self.before.chi3, after and after.chi3],
            ["chi4 (neighbours)", _ids(self.before.chi4), after and _ids(after.chi4)],
            ["depth", self.before.depth, after and after.depth],
            ["contact force", self.before.contact_force, after and after.contact_force],
        ]
        tables.append(Table("state", ("", "before", "after"), state))
        return tables

    def as_dict(self) -> dict:
        """The fields as plain lists and numbers (JSON-ready; NaN and None as None)."""
        return _jsonable(asdict(self))

    def to_json(self, path: str | os.PathLike) -> Path:
        """Write :meth:`as_dict` as JSON, atomically."""
        text = json.dumps(self.as_dict(), indent=1, allow_nan=False) + "\n"
        return write_atomically(path, lambda p: p.write_text(text, encoding="utf-8"))

    def to_csv(self, path: str | os.PathLike) -> Path:
        """Write the incoming signals as CSV (``kind, source, fx, fy, fz, how``), atomically."""

        def write(file: Path) -> None:
            with open(file, "w", newline="", encoding="utf-8") as handle:
                rows = csv.writer(handle)
                rows.writerow(("kind", "source", "fx", "fy", "fz", "how"))
                for s in self.signals:
                    source = "" if s.source is None else s.source
                    rows.writerow((s.kind, source, *(repr(float(c)) for c in s.vector), s.detail))

        return write_atomically(path, write)

    def __repr__(self) -> str:
        after = "terminates" if self.after is None else f"chi1 -> {_v(self.after.chi1)}"
        return (f"Explanation(node={self.node}, round={self.round}, {len(self.signals)} signals, "
                f"F={_v(self.total)}, {after})")  # fmt: skip


def _v(vector) -> str:
    return "[" + ", ".join(f"{float(c):.6g}" for c in vector) + "]"


def _chi2(chi2: dict) -> str:
    return "{" + ", ".join(f"{t}: {w:.4g}" for t, w in sorted(chi2.items())) + "}"


def _ids(ids: tuple) -> str:
    return f"{len(ids)}: {list(ids)}" if len(ids) <= 6 else f"{len(ids)} nodes"


# --- the parts of the round, for one node ------------------------------------------------------


def _row(correspondences, node: int) -> int | None:
    hits = np.flatnonzero(correspondences.vertices == node)
    return int(hits[0]) if hits.size else None


def _internal_signals(network, weights, positions, node) -> list[Signal]:
    """``formulas.internal_signal`` of every internal edge toward ``node``, ascending source."""
    edges = network.internal_edges
    d = positions - network.rest_positions
    K = network.materials[network.object_index[node]].K
    out = []
    for k in np.flatnonzero((edges == node).any(axis=1)):
        source = int(edges[k, 0] if edges[k, 1] == node else edges[k, 1])
        vector = formulas.internal_signal(K, weights[k], d[source], d[node])
        out.append(
            Signal("internal", source, vector, f"c = {weights[k]:g}: c K (d_{source} - d_v)")
        )
    return sorted(out, key=lambda s: s.source)


def _internal_force(network, weights, positions, node) -> np.ndarray:
    total = np.zeros(3)
    for signal in _internal_signals(network, weights, positions, node):
        total = total + signal.vector
    return total


def _external_signals(scheduler, weights, positions, node) -> list[Signal]:
    """The signals of the external edges toward ``node`` under the run's contact model."""
    engine, network, model = scheduler.engine, scheduler.network, scheduler.model
    corr = engine.correspondences
    out = []
    if model.name == "transmitted":
        row = _row(corr, node)
        if row is None:
            return out
        numerator, divisor, empty = transmission_shares(corr, model.split, network.n_nodes)
        for e in range(corr.offsets[row], corr.offsets[row + 1]):
            source = int(corr.targets[e])
            carried = _internal_force(network, weights, positions, source)
            vector = formulas.external_signal(carried, divisor[e], numerator[e])
            how = (f"{numerator[e]:.4g} / {divisor[e]:.4g} of the internal force on {source}"
                   + (" (#chi2 = 0: divided by 1)" if empty[e] else ""))  # fmt: skip
            out.append(Signal("external", source, vector, how))
        return out
    # the detector's rows, then the crease rows that go with them (dynnet.contact.creases)
    extra, extra_forces = model.crease_state(corr)
    forces = np.r_[np.asarray(engine.contact_forces, float), extra_forces]
    nodes, coefficients = (
        np.concatenate(pair) for pair in zip(contact_nodes(corr), contact_nodes(extra), strict=True)
    )
    normals = np.concatenate([np.asarray(corr.normals, float).reshape(-1, 3), extra.normals])
    for row in range(len(nodes)):
        members = nodes[row].tolist()
        if node not in members:
            continue
        lam, normal = forces[row], normals[row]
        if members[0] == node:  # the contact vertex: beta_m lambda n from each corner m
            for m, beta in zip(members[1:], -coefficients[row, 1:], strict=True):
                vector = formulas.contact_signal(beta, lam, normal)
                out.append(Signal("contact", m, vector, f"beta {beta:.4g} x lambda {lam:.4g} n"))
        else:  # a corner of the triangle vertex members[0] touches: -beta lambda n
            beta = -coefficients[row, members.index(node)]
            vector = formulas.contact_signal(-beta, lam, normal)
            out.append(Signal("contact", members[0], vector,
                              f"-beta {beta:.4g} x lambda {lam:.4g} n (reaction)"))  # fmt: skip
    return sorted(out, key=lambda s: s.source)


def _neighbours(network, model, correspondences, node) -> tuple[int, ...]:
    """What ``chi4`` of ``node`` holds: its internal neighbours and external edge partners."""
    edges = network.internal_edges
    ids = set(edges[(edges == node).any(axis=1)].ravel().tolist())
    ids |= {u for pair in model.edge_pairs(correspondences) if node in pair for u in pair}
    ids.discard(node)
    return tuple(sorted(ids))


def _state(scheduler, positions, correspondences, contact_forces, depths, node, chi3):
    row = _row(correspondences, node)
    chi2, depth, force = {}, 0.0, None
    if row is not None:
        a, b = correspondences.offsets[row], correspondences.offsets[row + 1]
        chi2 = dict(zip(correspondences.targets[a:b].tolist(),
                        correspondences.weights[a:b].tolist(), strict=True))  # fmt: skip
        depth = float(depths[row])
        if correspondences.on_surface:
            force = float(contact_forces[row])
    neighbours = _neighbours(scheduler.network, scheduler.model, correspondences, node)
    return NodeState(np.array(positions[node], dtype=float), chi2, int(chi3), neighbours, depth,
                     force)  # fmt: skip


def _depths(scheduler, chi1_prime, after, correspondences) -> np.ndarray:
    """The depth of every row as the scheduler measures it (before or after the correction)."""
    from dynnet.scheduler import penetrations

    at = chi1_prime if scheduler.options["depth"] == "before" else after
    return penetrations(at, correspondences)


def explain_step(scheduler: Scheduler, node: int) -> Explanation:
    """Explain the round ``scheduler.step()`` would run next for ``node``, without running it
    (the scheduler, its network and detector are left as they were)."""
    network, engine = scheduler.network, scheduler.engine
    require(isinstance(node, (int, np.integer)) and 0 <= node < network.n_nodes, "node", node,
            f"must be a node id in 0 .. {network.n_nodes - 1}")  # fmt: skip
    node = int(node)
    engine.snapshot()
    force, empty = engine.forces()
    record, magnitude, depth = scheduler._measure(force, empty)
    positions = engine.positions()
    weights = internal_weights(network, scheduler.options["internal_weights"])
    signals = _internal_signals(network, weights, positions, node)
    signals += _external_signals(scheduler, weights, positions, node)
    signals.append(Signal("input", None, np.array(network.external_input[node]), "s(v,in)"))
    total = np.zeros(3)
    for signal in signals:
        total = total + signal.vector
    rounds = scheduler.rounds
    before = _state(scheduler, positions, engine.correspondences, engine.contact_forces, depth,
                    node, rounds)  # fmt: skip
    common = dict(node=node, object=int(network.object_index[node]),
                  status=int(network.status[node]), round=rounds, mode=scheduler.mode,
                  before=before, signals=tuple(signals), total=total)  # fmt: skip
    verdict = scheduler.verdict(record, magnitude)
    if verdict is not None:
        return Explanation(**common, verdict=verdict)
    alpha = float(copy.deepcopy(scheduler.step_rule)(rounds, [*scheduler.history, record]))
    chi1_prime_all = engine.transition(force, alpha, scheduler.momentum)
    if scheduler.blown_up(chi1_prime_all):
        return Explanation(**common, verdict="diverged", alpha=alpha)
    status = int(network.status[node])
    K_inv = network.materials[network.object_index[node]].K_inv
    chi1, previous = positions[node], _previous(engine, node)
    transition_term = formulas.transition(np.zeros(3), status, alpha, K_inv, total)
    chi1_prime = formulas.momentum(formulas.transition(chi1, status, alpha, K_inv, total), chi1,
                                   previous, scheduler.momentum)  # fmt: skip
    # the global part of the round, by the run's own detector (a copy) and contact model
    probe = copy.copy(scheduler)
    probe.detector = copy.deepcopy(scheduler.detector)
    corr = probe.detect(chi1_prime_all)
    old = (engine.correspondences, engine.contact_forces)
    model = copy.copy(scheduler.model)  # its crease state stays the scheduler's
    after_all, forces = model.correct(engine, chi1_prime_all, corr, alpha, old)
    row = _row(corr, node)
    weight, target, pushes = None, None, []
    after = chi1_prime
    if scheduler.model.name == "transmitted":
        if row is not None:
            weight = float(correction_weights(network, corr, scheduler.model.correction)[row])
            a, b = corr.offsets[row], corr.offsets[row + 1]
            target = formulas.correspondence_target(chi1_prime_all, corr.targets[a:b],
                                                    corr.weights[a:b])  # fmt: skip
            after = formulas.correction(chi1_prime, status, weight, target)
    else:
        rows, change = model.last_rows, model.last_change  # every row, creases included
        nodes, coefficients = contact_nodes(rows)
        push = np.zeros(3)
        for r in np.flatnonzero((nodes == node).any(axis=1)):
            coefficient = coefficients[r, nodes[r].tolist().index(node)]
            vector = formulas.contact_signal(coefficient, change[r], rows.normals[r])
            pushes.append(Signal("contact", int(nodes[r, 0]), vector,
                                 f"{coefficient:.4g} x change {change[r]:.4g} of the contact force "
                                 f"of {int(nodes[r, 0])}"))  # fmt: skip
            push = push + vector
        if pushes:
            weight = alpha
            after = formulas.transition(chi1_prime, status, alpha, K_inv, push)
    after_depths = _depths(scheduler, chi1_prime_all, after_all, corr)
    after_state = _state(scheduler, after_all, corr, forces, after_depths, node, rounds + 1)
    after_state = replace(after_state, chi1=np.array(after, dtype=float))
    return Explanation(
        **common, verdict=None, alpha=alpha, K_inv=K_inv, K_inv_total=K_inv @ total,
        transition_term=transition_term, momentum=float(scheduler.momentum),
        momentum_term=formulas.momentum(np.zeros(3), chi1, previous, scheduler.momentum),
        chi1_prime=chi1_prime,
        correction_weight=weight, correction_target=target, correction_signals=tuple(pushes),
        correction_term=after - chi1_prime, after=after_state,
    )  # fmt: skip


def _previous(engine, node: int) -> np.ndarray:
    """``chi1`` one round earlier (the momentum term's), from the engine's arrays or nodes."""
    previous = getattr(engine, "chi1_previous", None)
    if previous is not None:
        return np.array(previous[node], dtype=float)
    return np.array(engine.network.node(node).chi1_previous, dtype=float)


# --- reaching a state: a scheduler, a network replayed, or a saved run -------------------------


def _fresh(network: DynamicNetwork) -> DynamicNetwork:
    """A new network with the same constants (its nodes at rest, no state yet)."""
    clone = DynamicNetwork(
        network.rest_positions, network.object_index, network.status, network.internal_edges,
        network.materials, network.faces, network.face_object, network.external_input,
        network.all_external_edges, network.names,
    )  # fmt: skip
    clone.assembly = network.assembly
    return clone


def _advance(scheduler: Scheduler, round: int) -> Scheduler:
    require(isinstance(round, (int, np.integer)) and round >= 0, "round", round,
            "must be an int >= 0")  # fmt: skip
    scheduler.initialise()
    while scheduler.rounds < round:
        if not scheduler.step():
            raise InputError(f"round = {round}: the run ends at round {scheduler.rounds} "
                             f"({scheduler.status})")  # fmt: skip
    return scheduler


def replay(directory: str | os.PathLike, round: int) -> Scheduler:
    """A scheduler in the state of round ``round`` of a saved run, rebuilt from its report.

    The network and detector come from the scenario stored in ``report.json``, the settings
    from the report; the run is deterministic, so running ``round`` rounds again reaches the
    saved state. When the run saved a trace, the replayed positions are checked against it.
    """
    from dynnet.results import read_results
    from dynnet.scenarios.loader import parse_scenario

    results = read_results(directory)
    report = results.report
    if report.get("engine") == "direct":
        auto = "engine_choice" in report.get("settings", {})
        chosen = " (--engine auto chose it)" if auto else ""
        raise InputError(
            f"{str(directory)!r}: a run of the direct solver{chosen} has no rounds to replay; "
            "run the scenario with --engine vectorized to explain its rounds"
        )
    saved = report.get("scenario") or {}
    if not saved.get("text"):
        raise InputError(f"{str(directory)!r}: report.json holds no scenario text to rebuild the "
                         "network from (write it with dynnet run)")  # fmt: skip
    path = None if saved.get("path") is None else Path(saved["path"])
    scenario = parse_scenario(  # mesh files relative to the scenario file, repaired as in the run
        saved["text"], name=saved.get("name"), path=path,
        base_dir=None if path is None else path.parent, repair=bool(report.get("mesh_repairs")),
    )  # fmt: skip
    settings = report.get("settings", {})
    mode = report.get("mode", "converging")
    scheduler = Scheduler(
        scenario.network(), scenario.detector(mode), mode=mode, options=report.get("options"),
        alpha=settings.get("alpha"), gamma=settings.get("gamma", 0.1),
        beta=settings.get("beta", 0.0), eps1=report["eps1"], eps2=report["eps2"],
        max_rounds=settings.get("max_rounds", 1000), engine=report.get("engine", "object"),
    )  # fmt: skip
    _advance(scheduler, round)
    trace_file = Path(directory) / "trace.npz"
    if trace_file.is_file():
        trace = results.trace
        hits = np.flatnonzero(trace.rounds == round)
        if hits.size:
            saved_chi1 = trace.chi1[hits[0]]
            replayed = scheduler.engine.positions()[trace.nodes]
            if not np.allclose(replayed, saved_chi1, rtol=1e-9, atol=1e-12):
                raise InputError(f"{str(directory)!r}: replaying round {round} does not reach the "
                                 "saved trace's state (was it written by another dynnet "
                                 "version?)")  # fmt: skip
    return scheduler


def explain(source, node: int, *, round: int | None = None, **run_options) -> Explanation:
    """Explain round ``round`` of node ``node`` (sections 2.9-2.12): see :class:`Explanation`.

    Parameters
    ----------
    source : Scheduler, DynamicNetwork or path
        A scheduler between rounds (its next round is explained; ``round`` must be None or its
        current round); a network (a fresh copy is run to ``round`` with ``run_options``, the
        keyword arguments of :class:`~dynnet.scheduler.Scheduler`, e.g. ``detector``, ``mode``,
        ``alpha``; the network itself is not touched); or a results directory written by
        ``dynnet run`` (the run is replayed to ``round`` from its report: :func:`replay`).
    node : int
    round : int, optional
        The state the round starts from (0: the initial state of 2.10). Default 0, or the
        scheduler's current round.
    """
    if isinstance(source, Scheduler):
        require(round is None or round == source.rounds, "round", round,
                f"this scheduler is at round {source.rounds}")  # fmt: skip
        require(not run_options, "run_options", sorted(run_options),
                "a scheduler already has its settings")  # fmt: skip
        return explain_step(source, node)
    round = 0 if round is None else round
    if isinstance(source, DynamicNetwork):
        detector = run_options.pop("detector", None)
        scheduler = Scheduler(_fresh(source), detector, **run_options)
        return explain_step(_advance(scheduler, round), node)
    if isinstance(source, (str, os.PathLike)):
        require(not run_options, "run_options", sorted(run_options),
                "a saved run is replayed with its own settings")  # fmt: skip
        return explain_step(replay(source, round), node)
    raise TypeError(f"source: {type(source).__name__} is not a Scheduler, a DynamicNetwork or a "
                    "results directory")  # fmt: skip
