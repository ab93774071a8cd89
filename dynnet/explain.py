"""What one round does to one node, with the paper's equations filled in (sections 2.9-2.12).

:func:`explain` takes a state of a run (a :class:`~dynnet.solve.scheduler.Scheduler` between rounds,
a network and the round to replay it to, or a saved results directory) and returns an
:class:`Explanation` of node ``v``'s round from it:

* every incoming signal (section 2.11): internal edges ``c K (d_source - d_v)``, external edges
  (the paper: the source's internal force over ``#chi2``; the converging mode: contact forces
  ``beta lambda n``), and ``s(v,in)`` (2.8), and their sum ``F``;
* the transition (2.9): ``alpha``, ``K_inv F``, ``chi1(t') = chi1 + Status alpha K_inv F``, plus
  the momentum term of the converging mode;
* the correction: the paper's ``w Status (target - chi1(t'))`` with ``w = k_other / (k_self +
  k_other)``, or the converging mode's contact signals of the change of the contact forces;
* ``chi1`` .. ``chi4``, the penetration depth and the contact force before and after.

The explanation is not a second copy of the round: the run's own scheduler runs it (on a copy
when a live scheduler is explained) and hands over what its engine computed for every node
(:meth:`~dynnet.solve.scheduler.Scheduler.step`'s ``capture``): the total force, ``alpha``,
``chi1(t')``, the correspondences and contact forces, the committed ``chi1(t+1)`` and the depths.
Only the parts of those sums, for the one node, are spelled out with the functions of
:mod:`dynnet.formulas` that the engines call, so the page adds up to the engine's numbers (tested
on both modes and both engines). :meth:`Explanation.to_markdown` writes it for a handout.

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
import warnings
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from dynnet import formulas, vocabulary
from dynnet.contact.creases import ContactRows
from dynnet.contact.edges import EDGE_GAP, target_gaps
from dynnet.contact.force import compliance, contact_nodes
from dynnet.contact.transmitted import transmission_shares
from dynnet.errors import InputError, require
from dynnet.files.atomic import write_atomically
from dynnet.files.results import read_results
from dynnet.inspection import Inspectable, Table, fields, format_value
from dynnet.inspection import jsonable as _jsonable
from dynnet.network import DynamicNetwork
from dynnet.scenarios.loader.scenario import parse_scenario
from dynnet.solve.scheduler import Scheduler, correction_weights

__all__ = ["ContactUpdate", "Explanation", "NodeState", "Signal", "explain", "explain_captured",
           "replay"]  # fmt: skip

#: where the converging mode's contact forces are explained
CONVERGING_DOCS = "docs/converging.md"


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
class ContactUpdate:
    """One contact of the converging mode's correction (docs/converging.md) that moves the node:
    the contact of ``vertex``, its force ``carried`` into the round and ``force`` after the update
    from its ``gap`` at ``chi1(t')`` and its ``compliance`` ``D``
    (:func:`dynnet.formulas.contact_force_update`), the ``change``, and what the change puts on
    the node (``coefficient`` ``+1`` on the vertex, ``-beta_m`` on a corner; ``signal`` =
    ``coefficient change n``)."""

    vertex: int
    carried: float
    gap: float
    compliance: float
    force: float
    change: float
    coefficient: float
    signal: np.ndarray
    #: the gap the row is driven to: the margin, or for an edge-edge row
    #: (:mod:`dynnet.contact.edges`) its share of it
    target: float = 0.0
    #: a kept row (:func:`dynnet.contact.force.contact_rows`): its force after the update is at
    #: most ``(1 - RELEASE)`` of ``carried``
    kept: bool = False


@dataclass(frozen=True, eq=False)
class Explanation(Inspectable):
    """Node ``node``'s round ``round``: the state before, the signals, the transition, the
    correction, the state after (None when the run terminates on this state: see ``verdict``).

    Every aggregate is what the engine computed in that round (``total`` the force it summed,
    ``chi1_prime`` the transition's result, ``after`` the committed state): see
    :meth:`dynnet.Scheduler.step`'s ``capture``. The parts (``signals``, the factors) are the
    same formulas spelled out for this node, so the page adds up to the engine's numbers.

    ``transition_term`` is ``Status alpha K_inv F``; ``momentum_term`` ``mu (chi1 -
    chi1_previous)``; ``correction_term`` ``chi1(t+1) - chi1(t')``; ``correction_weight`` the
    paper's ``w`` (``correction_rule`` says how it was made) or, with contact forces, the
    ``alpha`` of the push; ``contact_updates`` the converging mode's contact forces that moved
    the node in the correction, ``correction_signals`` their signals on the node.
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
    object_name: str = ""
    rest_position: np.ndarray | None = None
    correction_rule: str | None = None
    contact_updates: tuple[ContactUpdate, ...] = ()

    def _tables(self) -> list[Table]:
        status = vocabulary.MOBILE if self.status else vocabulary.FIXED
        name = self.object_name or f"object {self.object}"
        head = f"node {self.node} ({name}, {status}), round {self.round}, mode {self.mode!r}"
        rows = [("verdict", self.verdict or "go on (a round is run)"),
                ("P (rest position)", self.rest_position)]  # fmt: skip
        tables = [fields(head, rows)]
        incoming = [s for s in self.signals if s.kind != "contact"]
        contact = [s for s in self.signals if s.kind == "contact"]
        incoming_sum, contact_sum = _sum(incoming), _sum(contact)
        notes = [f"sum = {_v(incoming_sum)}" if contact else f"F = sum = {_v(self.total)}"]
        tables.append(
            Table(
                "incoming signals (section 2.11)",
                ("kind", "source", "signal", "how"),
                [[s.kind, s.source, s.vector, s.detail] for s in incoming],
                notes,
            )
        )
        if contact:
            tables.append(Table(
                f"contact forces (the converging mode's addition, {CONVERGING_DOCS})",
                ("source", "signal", "how"),
                [[s.source, s.vector, s.detail] for s in contact],
                [f"sum = {_v(contact_sum)}",
                 f"F = incoming signals + contact forces = {_v(incoming_sum)} + "
                 f"{_v(contact_sum)} = {_v(self.total)}"],
            ))  # fmt: skip
        if self.after is not None:
            tables += self._round_tables()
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

    def _round_tables(self) -> list[Table]:
        moving = self.momentum not in (None, 0.0)
        chi1_prime = "chi1(t') = chi1 + Status alpha K_inv F" + (
            " + mu (chi1 - chi1_previous)" if moving else "")  # fmt: skip
        rows = [("F", self.total), ("alpha", self.alpha), ("K_inv", self.K_inv.tolist()),
                ("K_inv F", self.K_inv_total), ("Status", self.status),
                ("Status alpha K_inv F", self.transition_term)]  # fmt: skip
        if moving:
            rows += [("mu (momentum)", self.momentum),
                     ("mu (chi1 - chi1_previous)", self.momentum_term)]  # fmt: skip
        rows += [("chi1", self.before.chi1), (chi1_prime, self.chi1_prime)]
        tables = [fields("transition (section 2.9)", rows)]
        result = ("chi1(t+1) = chi1(t') + term", self.after.chi1)
        if self.contact_updates:
            tables.append(Table(
                f"contact force update (the converging mode's correction, {CONVERGING_DOCS})",
                ("contact of", "lambda before", "gap at chi1(t')", "D", "lambda after",
                 "change", "coefficient", "change's signal on the node"),
                [[u.vertex, u.carried, u.gap, u.compliance, u.force, u.change, u.coefficient,
                  u.signal] for u in self.contact_updates],
                [self.correction_rule],
            ))  # fmt: skip
            push = _sum(self.correction_signals)
            rows = [("sum of the change's signals", push), ("alpha", self.alpha),
                    ("K_inv (sum)", self.K_inv @ push),
                    ("term: Status alpha K_inv (sum)", self.correction_term), result]  # fmt: skip
            tables.append(fields("correction", rows))
        elif self.correction_weight is not None:
            rows = [("chi2(t') (detected at chi1(t'))", _chi2(self.after.chi2)),
                    ("target: sum of weight x chi1(t') of chi2", self.correction_target),
                    ("w", f"{format_value(self.correction_weight)}  ({self.correction_rule})"),
                    ("target - chi1(t')", self.correction_target - self.chi1_prime),
                    ("term: Status w (target - chi1(t'))", self.correction_term),
                    result]  # fmt: skip
            tables.append(fields("correction (section 2.9)", rows))
        else:
            why = "no corresponding vertex at chi1(t'), no contact force of the node changed"
            tables.append(fields("correction", [("none", why), result]))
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
    return format_value(np.asarray(vector, dtype=float))


def _sum(signals) -> np.ndarray:
    total = np.zeros(3)
    for signal in signals:
        total = total + signal.vector
    return total


def _chi2(chi2: dict) -> str:
    return "{" + ", ".join(f"{t}: {format_value(w)}" for t, w in sorted(chi2.items())) + "}"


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
        out.append(Signal("internal", source, vector,
                          f"c = {format_value(weights[k])}: c K (d_{source} - d_v)"))  # fmt: skip
    return sorted(out, key=lambda s: s.source)


def _external_signals(scheduler, positions, corr, forces, node, extra=None) -> list[Signal]:
    """The signals of the external edges toward ``node`` under the run's contact model: the
    paper's transmitted internal force, or the converging mode's contact forces (the detector's
    rows, then ``extra``: the crease rows and their forces, :mod:`dynnet.contact.creases`)."""
    network, model, weights = scheduler.network, scheduler.model, scheduler._weights
    out = []
    if model.name == "transmitted":
        row = _row(corr, node)
        if row is None:
            return out
        numerator, divisor, empty = transmission_shares(corr, model.split, network.n_nodes)
        for e in range(corr.offsets[row], corr.offsets[row + 1]):
            source = int(corr.targets[e])
            carried = _sum(_internal_signals(network, weights, positions, source))
            vector = formulas.external_signal(carried, divisor[e], numerator[e])
            how = (
                f"{format_value(numerator[e])} / {format_value(divisor[e])} of the internal "
                f"force on {source}" + (" (#chi2 = 0: divided by 1)" if empty[e] else "")
            )
            out.append(Signal("external", source, vector, how))
        return out
    rows, forces = _all_rows(corr, forces, extra)
    nodes, coefficients = contact_nodes(rows)
    for row in np.flatnonzero((nodes == node).any(axis=1)):
        members = nodes[row].tolist()
        lam, normal = forces[row], rows.normals[row]
        if rows.faces[row] < 0:  # an edge-edge row (contact.edges): c lambda n, from the other edge
            mine = members.index(node)
            c = coefficients[row, mine]
            others = [j for j in range(4) if (j < 2) != (mine < 2)]
            total = float(np.abs(coefficients[row, others]).sum()) or 1.0
            for j in others:
                share = abs(coefficients[row, j]) / total
                vector = formulas.contact_signal(c * share, lam, normal)
                out.append(Signal("contact", members[j], vector,
                                  f"edge-edge: c {format_value(c)} x share {format_value(share)} "
                                  f"x lambda {format_value(lam)} x n {_v(normal)}"))  # fmt: skip
        elif members[0] == node:  # the contact vertex: beta_m lambda n from each corner m
            for m, beta in zip(members[1:], -coefficients[row, 1:], strict=True):
                vector = formulas.contact_signal(beta, lam, normal)
                out.append(Signal("contact", m, vector, f"beta {format_value(beta)} x lambda "
                                  f"{format_value(lam)} x n {_v(normal)}"))  # fmt: skip
        else:  # a corner of the triangle vertex members[0] touches: -beta lambda n
            beta = -coefficients[row, members.index(node)]
            vector = formulas.contact_signal(-beta, lam, normal)
            out.append(Signal("contact", members[0], vector,
                              f"-beta {format_value(beta)} x lambda {format_value(lam)} x n "
                              f"{_v(normal)} (reaction)"))  # fmt: skip
    return sorted(out, key=lambda s: s.source)


def _all_rows(corr, forces, extra):
    """The detector's contact rows with ``extra`` (crease rows and their forces) joined after
    them: ``(ContactRows, forces)``."""
    rows = ContactRows.of(corr) if len(corr) else ContactRows.empty()
    forces = np.asarray(forces, dtype=float)
    if extra is not None and len(extra[0]):
        rows, forces = rows.join(extra[0]), np.r_[forces, np.asarray(extra[1], dtype=float)]
    return rows, forces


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


def _transmitted_correction(scheduler, c, node) -> dict:
    """The paper's correction of ``node`` (section 2.9): its weight, the rule that made it and
    the target, with the run's correspondences at ``chi1(t')``."""
    network, corr = scheduler.network, c["after_correspondences"]
    row = _row(corr, node)
    if row is None:
        return {}
    rule = scheduler.model.correction
    weight = float(correction_weights(network, corr, rule)[row])
    a, b = corr.offsets[row], corr.offsets[row + 1]
    if rule == "half":
        how = "the paper's 1/2"
    else:
        k = network.k[network.object_index]
        k_other = float(np.dot(corr.weights[a:b], k[corr.targets[a:b]]))
        how = (f"k_other / (k_self + k_other) = {format_value(k_other)} / "
               f"({format_value(k[node])} + {format_value(k_other)})")  # fmt: skip
    target = formulas.correspondence_target(c["chi1_prime"], corr.targets[a:b], corr.weights[a:b])
    return {"correction_weight": weight, "correction_rule": how, "correction_target": target}


def _force_correction(scheduler, c, node) -> dict:
    """The converging mode's correction of ``node``: every contact row it takes part in whose
    force changed (the detector's, the crease rows and the kept rows of
    :mod:`dynnet.contact.creases`, as the model's correction left them), and the signals of the
    change on it (docs/converging.md)."""
    rows, change = c["after_rows"], c["after_change"]
    if not len(rows):
        return {}
    forces = np.r_[np.asarray(c["after_contact_forces"], float),
                   np.asarray(c["after_extra"][1], float)]  # fmt: skip
    carried = forces - change
    D = compliance(scheduler.network, rows)
    target = target_gaps(rows, scheduler.model.margin)
    nodes, coefficients = contact_nodes(rows)
    updates, pushes = [], []
    for r in np.flatnonzero((nodes == node).any(axis=1)):
        if change[r] == 0.0:
            continue
        coefficient = float(coefficients[r, nodes[r].tolist().index(node)])
        vector = formulas.contact_signal(coefficient, float(change[r]), rows.normals[r])
        vertex = int(nodes[r, 0])
        updates.append(ContactUpdate(vertex, float(carried[r]), float(rows.gaps[r]), float(D[r]),
                                     float(forces[r]), float(change[r]), coefficient,
                                     vector, float(target[r]),
                                     bool(r >= c.get("after_kept_from", len(rows)))))  # fmt: skip
        pushes.append(
            Signal(
                "contact",
                vertex,
                vector,
                f"{format_value(coefficient)} x change "
                f"{format_value(float(change[r]))} of the contact force of {vertex}",
            )
        )
    if not updates:
        return {}
    model = scheduler.model
    rule = (f"lambda after = max(0, lambda before - omega (gap - margin) / (alpha D)), omega = "
            f"{format_value(model.omega)}, margin = {format_value(model.margin)}")  # fmt: skip
    if any(u.target != model.margin for u in updates):
        rule += f" ({format_value(EDGE_GAP * model.margin)} for an edge-edge row)"
    return {"correction_weight": c["alpha"], "contact_updates": tuple(updates),
            "correction_signals": tuple(pushes), "correction_rule": rule}  # fmt: skip


def explain_captured(scheduler: Scheduler, node: int, c: dict) -> Explanation:
    """The :class:`Explanation` of ``node`` from what :meth:`Scheduler.step` captured in ``c``
    (its ``capture`` dict) for the round it ran."""
    network = scheduler.network
    positions = c["chi1"]
    signals = _internal_signals(network, scheduler._weights, positions, node)
    signals += _external_signals(scheduler, positions, c["correspondences"], c["contact_forces"],
                                 node, c.get("extra"))  # fmt: skip
    signals.append(Signal("input", None, np.array(network.external_input[node]), "s(v,in)"))
    total = np.array(c["force"][node], dtype=float)
    before = _state(scheduler, positions, c["correspondences"], c["contact_forces"], c["depth"],
                    node, c["round"])  # fmt: skip
    b = int(network.object_index[node])
    common = dict(node=node, object=b, status=int(network.status[node]), round=c["round"],
                  mode=scheduler.mode, before=before, signals=tuple(signals), total=total,
                  object_name=str(network.names[b]),
                  rest_position=np.array(network.rest_positions[node]))  # fmt: skip
    verdict = c["verdict"]
    if "alpha" not in c:
        return Explanation(**common, verdict=verdict)
    alpha = float(c["alpha"])
    if "after_chi1" not in c:  # the transition blew up
        return Explanation(**common, verdict=verdict, alpha=alpha,
                           chi1_prime=np.array(c["chi1_prime"][node]))  # fmt: skip
    status = int(network.status[node])
    K_inv = network.materials[b].K_inv
    chi1, previous = positions[node], c["chi1_previous"][node]
    chi1_prime = np.array(c["chi1_prime"][node], dtype=float)
    after = np.array(c["after_chi1"][node], dtype=float)
    if scheduler.model.name == "transmitted":
        correction = _transmitted_correction(scheduler, c, node)
    else:
        correction = _force_correction(scheduler, c, node)
    after_state = _state(
        scheduler,
        c["after_chi1"],
        c["after_correspondences"],
        c["after_contact_forces"],
        c["after_depth"],
        node,
        c["round"] + 1,
    )
    return Explanation(
        **common, verdict=None, alpha=alpha, K_inv=K_inv, K_inv_total=K_inv @ total,
        transition_term=formulas.transition(np.zeros(3), status, alpha, K_inv, total),
        momentum=float(scheduler.momentum),
        momentum_term=formulas.momentum(np.zeros(3), chi1, previous, scheduler.momentum),
        chi1_prime=chi1_prime, correction_term=after - chi1_prime, after=after_state,
        **correction,
    )  # fmt: skip


def explain_step(scheduler: Scheduler, node: int) -> Explanation:
    """Explain the round ``scheduler.step()`` would run next for ``node``, without running it:
    a copy of the scheduler runs it and the explanation reads what its engine computed (the
    scheduler, its network and detector are left as they were)."""
    _check_node(scheduler.network, node)
    return _run_and_explain(_copy_of(scheduler), int(node))


def _copy_of(scheduler: Scheduler) -> Scheduler:
    """A scheduler with ``scheduler``'s settings on a fresh copy of its network, in its state
    (:meth:`~dynnet.solve.scheduler.Scheduler.state` and ``restore``, the checkpoint's: the rounds
    from it are bit for bit the same), recording no trace."""
    with warnings.catch_warnings():  # the settings were warned about when the run was set up
        warnings.simplefilter("ignore")
        probe = Scheduler(
            _fresh(scheduler.network), copy.deepcopy(scheduler.detector), mode=scheduler.mode,
            options=dict(scheduler.options), eps1=scheduler.eps1, eps2=scheduler.eps2,
            max_rounds=scheduler.max_rounds, engine=scheduler.engine.name,
            stall_rounds=scheduler.stall_rounds, **scheduler._step_arguments,
        )  # fmt: skip
    probe.restore(scheduler.state())
    return probe


def _run_and_explain(scheduler: Scheduler, node: int) -> Explanation:
    """Run ``scheduler``'s next round, capturing it, and explain it for ``node``."""
    captured: dict = {}
    scheduler.step(capture=captured)
    return explain_captured(scheduler, node, captured)


def _check_node(network, node) -> None:
    require(isinstance(node, (int, np.integer)) and 0 <= node < network.n_nodes, "node", node,
            f"must be a node id in 0 .. {network.n_nodes - 1}")  # fmt: skip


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
        keyword arguments of :class:`~dynnet.solve.scheduler.Scheduler`, e.g. ``detector``,
        ``mode``, ``alpha``; the network itself is not touched); or a results directory written by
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
        _check_node(scheduler.network, node)
        return _run_and_explain(_advance(scheduler, round), int(node))
    if isinstance(source, (str, os.PathLike)):
        require(not run_options, "run_options", sorted(run_options),
                "a saved run is replayed with its own settings")  # fmt: skip
        scheduler = replay(source, round)
        _check_node(scheduler.network, node)
        return _run_and_explain(scheduler, int(node))
    raise TypeError(f"source: {type(source).__name__} is not a Scheduler, a DynamicNetwork or a "
                    "results directory")  # fmt: skip
