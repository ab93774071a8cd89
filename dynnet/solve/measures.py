"""The measures and setup every solver shares: depths (section 2.12), the internal edges'
factors (2.11), the fixed and held nodes, the arrays the certificate judges, the refusal of
scenes no round can resolve, the stall measure and the mode's default detector.

Below the solvers: the round scheduler (:mod:`dynnet.solve.scheduler`) and the direct solver
(:mod:`dynnet.solve.direct`) both call these, and neither imports the other.
``dynnet.solve.scheduler`` re-exports every name.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable

import numpy as np

from dynnet import formulas
from dynnet.certificate import Certificate, certify
from dynnet.collision.base import Correspondences, FunctionDetector
from dynnet.collision.detectors import NearestVertexDetector
from dynnet.collision.surface.detector import SurfacePointDetector
from dynnet.errors import InputError, InputTypeError, require
from dynnet.network import DynamicNetwork
from dynnet.solve.records import RoundRecord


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
    extra=None,
) -> dict[str, np.ndarray]:
    """The arrays the certificate judges (``state.npz``'s names) for a final state given by an
    engine: positions, correspondences, contact forces (None for a model without them), the
    internal edges' weights the engine used, and ``extra``: the contacts beyond one per vertex,
    ``(ContactRows, forces)`` (:mod:`dynnet.contact.creases`), if any."""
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
    if extra is not None and len(extra[0]):
        rows, forces = extra
        state["extra_contact_nodes"] = np.asarray(rows.nodes, dtype=np.int64)
        state["extra_contact_coefficients"] = np.asarray(rows.coefficients, dtype=float)
        state["extra_contact_normals"] = np.asarray(rows.normals, dtype=float)
        state["extra_contact_forces"] = np.asarray(forces, dtype=float)
    return state


def extra_contact_arrays(state: dict) -> dict[str, np.ndarray]:
    """The ``extra_contact_*`` arrays of a :func:`final_state` (empty when it has none)."""
    return {name: value for name, value in state.items() if name.startswith("extra_contact_")}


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


def default_detector(options: dict, length: float):
    """The mode's detector: closest surface points within the contact band (``options``
    ``correspondence = "surface"``), else the paper's nearest penetrating vertices."""
    if options["correspondence"] == "surface":
        return SurfacePointDetector(
            band=(options["band"] + options["margin"]) * length,
            hysteresis=options["hysteresis"] * length,
            deep=options["deep"],
        )
    return NearestVertexDetector()


def check_callback(callback) -> None:
    require(callback is None or callable(callback), "callback", callback,
            "must be None or a function of one RoundRecord")  # fmt: skip


def takes_one_argument(function: Callable) -> bool:
    """True for a plain ``Cv(positions)`` function (wrapped in FunctionDetector)."""
    try:
        parameters = inspect.signature(function).parameters.values()
    except (TypeError, ValueError):
        return False
    positional = [p for p in parameters if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)
                  and p.default is p.empty]  # fmt: skip
    return len(positional) == 1


def as_detector(detector, options: dict, length: float):
    """The detector a run uses: ``detector``, a plain ``Cv(positions)`` function wrapped in a
    :class:`~dynnet.collision.base.FunctionDetector`, or the mode's (:func:`default_detector`)
    when None; :class:`~dynnet.errors.InputTypeError` for anything not callable."""
    if detector is None:
        return default_detector(options, length)
    if not callable(detector):
        raise InputTypeError(f"detector = {detector!r}: must be callable (see dynnet.collision)")
    if takes_one_argument(detector):
        return FunctionDetector(detector)
    return detector
