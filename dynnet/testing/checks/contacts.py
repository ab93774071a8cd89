"""Each contact's forces: Newton's third law across it (action = reaction, section
2.11's external signals summed per pair of objects) and the contact forces
pushing only where the bodies touch."""

from __future__ import annotations

import math

import numpy as np

from dynnet.testing.checks.forces import forces
from dynnet.testing.checks.result import CheckResult
from dynnet.testing.checks.state import _S, default_tolerances

__all__ = [
    "action_equals_reaction",
    "assert_action_equals_reaction",
    "contacts_closed",
    "assert_contacts_closed",
]


def action_equals_reaction(state, tolerance: float = 0.05) -> CheckResult:
    """Newton's third law across each contact.

    For each pair of objects (a, b) in contact (a vertex of one corresponding to points of the
    other): the sum of the non-contact forces (internal, plus external input) on a's contact
    nodes must equal minus the sum on b's, within ``tolerance`` relative to the larger of the
    two (but to no less than ``n eps2 / tolerance`` for ``n`` contact nodes: each may be off
    balance by ``eps2``). A fixed contact node's support takes an unknown share of its load:
    when the state carries contact forces, such a node counts by ``-(its contact force)`` (the
    load the contact puts through it, what it would hold without the support); without contact
    forces (the paper's transmitted contact) a pair with fixed loaded contact nodes is not
    applicable. A node in two pairs has its load split in proportion to the contact forces (or
    correspondence weights) it gets from each. When the state carries contact forces, each
    contact's corner weights must sum to one (its forces ``+lambda n`` and ``-beta_m lambda n``
    then sum to zero: the state holds ``lambda``, ``n`` and ``beta``, not the forces, so this is
    all that the sum of one contact's forces can test) and ``lambda >= 0``.
    """
    s = _S(state)
    name = "action_equals_reaction"
    eps2 = default_tolerances(s)["eps2"]
    rows = s.contact_rows()
    lam = dict(zip(s.cv.tolist(), s.cf.tolist(), strict=True))
    # share[(a, b)][node]: how much of the node's contact load comes from the pair (a, b): with
    # contact forces lambda (corners beta lambda), else the correspondence weights
    share: dict[tuple[int, int], dict[int, float]] = {}
    for v, r in rows.items():
        a = int(s.obj[v])
        scale = abs(lam[v]) if s.has_contacts and v in lam else 1.0
        for w, beta in zip(s.corr[r, 1].tolist(), s.corr_w[r].tolist(), strict=True):
            b = int(s.obj[w])
            if a == b:
                continue
            key = (min(a, b), max(a, b))
            d = share.setdefault(key, {})
            d[v] = d.get(v, 0.0) + scale * abs(beta)
            d[w] = d.get(w, 0.0) + scale * abs(beta)
    # an extra contact (vertex-face in a crease, or edge-edge): every pair of its nodes across
    # the two objects carries lambda |c_i| |c_j|
    for nodes, coefficients, lam in zip(s.xn.tolist(), s.xc.tolist(), s.xf.tolist(), strict=True):
        a = int(s.obj[nodes[0]])
        mine = [(n, c) for n, c in zip(nodes, coefficients, strict=True) if s.obj[n] == a]
        other = [(n, c) for n, c in zip(nodes, coefficients, strict=True) if s.obj[n] != a]
        for v, cv in mine:
            for w, cw in other:
                b = int(s.obj[w])
                key = (min(a, b), max(a, b))
                d = share.setdefault(key, {})
                d[v] = d.get(v, 0.0) + abs(lam * cv * cw)
                d[w] = d.get(w, 0.0) + abs(lam * cv * cw)
    if not share:
        return CheckResult(name, None, tolerance, True, None, False, "no contact")
    total_share: dict[int, float] = {}
    pairs_of: dict[int, int] = {}
    for d in share.values():
        for node, x in d.items():
            total_share[node] = total_share.get(node, 0.0) + x
            pairs_of[node] = pairs_of.get(node, 0) + 1
    f = forces(s)
    load = f.internal + f.external
    if s.has_contacts:  # a support's reaction is unknown: a fixed node counts by its contact force
        fixed = s.status == 0
        load[fixed] = -f.contact[fixed]
    per_pair = []
    worst_rel, worst_pair, worst_node = -1.0, None, None
    ok = True
    for (a, b), d in sorted(share.items()):
        nodes = np.array(sorted(d))
        frac = np.array([
            1.0 if pairs_of[i] == 1 else
            (d[i] / total_share[i] if total_share[i] > 0 else 1.0 / pairs_of[i])
            for i in nodes
        ])  # fmt: skip
        ia, ib = nodes[s.obj[nodes] == a], nodes[s.obj[nodes] == b]
        fa, fb = frac[s.obj[nodes] == a], frac[s.obj[nodes] == b]
        sa, sb = (fa[:, None] * load[ia]).sum(axis=0), (fb[:, None] * load[ib]).sum(axis=0)
        fixed_a, fixed_b = bool(np.all(s.status[ia] == 0)), bool(np.all(s.status[ib] == 0))
        scale = max(np.linalg.norm(sa), np.linalg.norm(sb))
        mismatch = float(np.linalg.norm(sa + sb))
        # relative to the larger sum, but never to less than what the force tolerance resolves:
        # each contact node may be off balance by eps2, so n eps2 of mismatch is always allowed
        floor = len(nodes) * eps2 / tolerance if tolerance > 0 else 0.0
        rel = mismatch / max(scale, floor, 1e-300)
        # not applicable: a side held by a support (all its contact nodes fixed: one side fixed;
        # some: the support takes an unknown share), or a load below what the force tolerance
        # resolves (each contact node may be off balance by eps2)
        held = bool(np.any(s.status[nodes] == 0)) and not s.has_contacts
        reason = (
            "one side fixed" if (fixed_a or fixed_b) and not s.has_contacts
            else "fixed contact nodes" if held
            else None
        )  # fmt: skip
        applicable = reason is None
        entry = {
            "objects": (a, b), "nodes": (len(ia), len(ib)), "sum_a": sa.tolist(),
            "sum_b": sb.tolist(), "relative": rel, "applicable": applicable,
            "fixed_nodes": (int((s.status[ia] == 0).sum()), int((s.status[ib] == 0).sum())),
            "shared_nodes": int(sum(pairs_of[i] > 1 for i in nodes)),
            "not_applicable": reason,
        }  # fmt: skip
        per_pair.append(entry)
        if not applicable:
            continue
        if not rel <= tolerance:
            ok = False
        if rel > worst_rel or not math.isfinite(rel):
            worst_rel, worst_pair = rel, entry
            # the node of the larger side with the largest load, as a place to look
            side = ia if np.linalg.norm(sa) >= np.linalg.norm(sb) else ib
            worst_node = int(side[np.argmax(np.linalg.norm(load[side], axis=1))])
    # each contact's forces sum to zero: lambda n (1 - sum of its corner weights), i.e. the
    # weights sum to one (the forces are not in the state, only lambda, n and beta)
    contact_residual, contact_worst, negative = 0.0, None, []
    if len(s.cv):
        lam_scale = max(float(np.max(np.abs(s.cf))), eps2)
        for v, lam, nrm in zip(s.cv, s.cf, s.cn, strict=True):
            r = rows.get(int(v), np.zeros(0, np.int64))
            total = lam * nrm * (1.0 - s.corr_w[r].sum())
            res = float(np.linalg.norm(total))
            if res > contact_residual or not math.isfinite(res):
                contact_residual, contact_worst = res, int(v)
            if not lam >= 0:
                negative.append(int(v))
        contact_ok = contact_residual <= 1e-9 * lam_scale and not negative
        ok = ok and contact_ok
    else:
        contact_ok = True
    applicable = worst_pair is not None or len(s.cv) > 0
    parts = []
    if worst_pair is not None:
        a, b = worst_pair["objects"]
        parts.append(
            f"objects {a}/{b}: |S_a + S_b| / max = {worst_rel:.3g} (|S_a| = "
            f"{np.linalg.norm(worst_pair['sum_a']):.4g}, |S_b| = "
            f"{np.linalg.norm(worst_pair['sum_b']):.4g}, {sum(worst_pair['nodes'])} contact nodes)"
        )
    skipped = [p for p in per_pair if not p["applicable"]]
    if skipped:
        parts.append("n/a: " + ", ".join(
            f"objects {p['objects'][0]}/{p['objects'][1]} ({p['not_applicable']})" for p in skipped
        ))  # fmt: skip
    if len(s.cv):
        parts.append(
            f"contact force sums: max {contact_residual:.3g}"
            + (
                f" at vertex {contact_worst}"
                if not contact_ok and contact_worst is not None
                else ""
            )
            + (f"; lambda < 0 at vertices {negative[:5]}" if negative else "")
        )
    worst = worst_node
    if not contact_ok:
        worst = negative[0] if negative else contact_worst
    value = worst_rel if worst_pair is not None else None
    return CheckResult(
        name, value, tolerance, ok, worst, applicable, "; ".join(parts),
        {"pairs": per_pair, "contact_residual": contact_residual, "negative_forces": negative},
    )  # fmt: skip


def assert_action_equals_reaction(state, tolerance: float = 0.05) -> CheckResult:
    return action_equals_reaction(state, tolerance).raise_if_failed()


def contacts_closed(state, tolerance: float | None = None) -> CheckResult:
    """Contact forces only where the bodies touch: for every contact vertex with ``lambda > 0``,
    the gap ``n . (x_v - sum beta_m x_m)`` recomputed from the positions is within
    ``tolerance`` of the gap the run holds contacts at (``contact_margin`` of the state: the
    option ``margin`` times the mean edge length; 0 when absent; default tolerance ``0.01 L``); a
    larger gap there means a force pushing bodies apart that no longer touch. Not applicable
    without contact forces.
    """
    s = _S(state)
    name = "contacts_closed"
    if tolerance is None:
        tolerance = default_tolerances(s)["eps1"]
    if not len(s.cv):
        return CheckResult(name, None, tolerance, True, None, False, "no contact forces in state")
    rows = s.contact_rows()
    gaps = np.zeros(len(s.cv))
    for c, (v, nrm) in enumerate(zip(s.cv, s.cn, strict=True)):
        r = rows.get(int(v), np.zeros(0, np.int64))
        point = (s.corr_w[r, None] * s.x[s.corr[r, 1]]).sum(axis=0)
        gaps[c] = float(nrm @ (s.x[v] - point))
    active = s.cf > 0
    if not active.any():
        return CheckResult(name, 0.0, tolerance, True, None, True,
                           f"{len(s.cv)} contacts, none carries a force",
                           {"gaps": gaps, "active": 0})  # fmt: skip
    open_gap = np.where(active, np.abs(gaps - s.margin), -1.0)
    c = int(np.argmax(open_gap))
    value = float(open_gap[c])
    ok = value <= tolerance
    target = f"gap - margin {s.margin:.3g}" if s.margin else "gap"
    msg = (
        f"{int(active.sum())} of {len(s.cv)} contacts carry force; max |{target}| there "
        f"{value:.3g} at vertex {int(s.cv[c])} (lambda = {s.cf[c]:.4g})"
    )
    return CheckResult(name, value, tolerance, ok, int(s.cv[c]), True, msg,
                       {"gaps": gaps, "active": int(active.sum())})  # fmt: skip


def assert_contacts_closed(state, tolerance: float | None = None) -> CheckResult:
    return contacts_closed(state, tolerance).raise_if_failed()
