"""The certificate: the judge of a run's final state, which trusts nothing the solver computed.

A run of any engine or mode ends with :func:`certify` on its final state. The certificate redoes,
from the positions alone and with code of its own (:mod:`dynnet.certificate.geometry`: exact
inside and segment-triangle predicates; the forces below), what "converged" claims (sections 2.12
and 1: "the objects do not penetrate any more, the forces imposed on the vertices become
balanced"):

* ``fixed_nodes``: every node with ``Status = 0`` (section 2.5) is exactly at its rest position;
* ``vertices_inside``: every surface vertex of every object tested against every other object's
  closed surface; a vertex found inside fails the item when it lies deeper than ``eps1``;
* ``edge_crossings``: every surface edge of every object tested against every other object's
  triangles; any intersection fails (touching counts: the test is conservative);
* ``free_node_force``: the total force on every mobile node, recomputed from the positions
  (internal signals of section 2.11 with the run's edge weights, the contact forces of the state,
  the external input), below ``eps2``;
* ``third_law``: for each pair of objects in contact, the load each side's elastic body takes
  through its contact nodes (a mobile node's ``-(internal + external)`` force, what the contact
  must supply for the node to balance; a fixed node's contact force from the state, since its
  support takes the reaction) sums to zero within ``third_law_tolerance`` of the larger side.

It does not import the detector, the contact models, the engines or the formulas, and shares no
cache with them: a bug there cannot certify itself. ``converged`` means the solver's own
termination test held *and* every item passed (:func:`dynnet.run`); otherwise the run says which
item failed and where.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from dynnet.certificate import geometry
from dynnet.inspection import Inspectable, Table
from dynnet.inspection import jsonable as _plain

__all__ = ["ITEMS", "Certificate", "CertificateItem", "certify"]

#: The items of a certificate, in the order they are reported.
ITEMS = ("fixed_nodes", "vertices_inside", "edge_crossings", "free_node_force", "third_law")

#: Default relative tolerance of the third-law item (issue 10: action = reaction within 1 %).
THIRD_LAW_TOLERANCE = 0.01

#: Examples kept per item (the worst first).
_EXAMPLES = 5


@dataclass
class CertificateItem:
    """One check of the certificate.

    ``value`` is the measured quantity (a depth, a count, a force, a relative mismatch), ``limit``
    what it must not exceed, ``where`` the worst place (object names, node and face ids) and
    ``message`` one sentence saying what was found. ``evaluated`` is False when the item could not
    be computed (it then fails, and ``message`` says why).
    """

    name: str
    passed: bool
    value: float | int | None
    limit: float | int | None
    message: str
    where: dict = field(default_factory=dict)
    details: dict = field(default_factory=dict)
    evaluated: bool = True

    def as_dict(self) -> dict:
        return {
            "passed": bool(self.passed),
            "evaluated": bool(self.evaluated),
            "value": _plain(self.value),
            "limit": _plain(self.limit),
            "message": self.message,
            "where": _plain(self.where),
            **{k: _plain(v) for k, v in self.details.items()},
        }


@dataclass
class Certificate(Inspectable):
    """The judge's verdict on a final state: one :class:`CertificateItem` per check of
    :data:`ITEMS`, ``passed`` when all passed, and the time it took."""

    items: dict[str, CertificateItem]
    eps1: float
    eps2: float
    seconds: float = 0.0

    @property
    def passed(self) -> bool:
        return all(item.passed for item in self.items.values())

    def failed(self) -> list[CertificateItem]:
        return [item for item in self.items.values() if not item.passed]

    def __getitem__(self, name: str) -> CertificateItem:
        return self.items[name]

    def summary(self) -> str:
        """One line: "certified" or the failed items with where and by how much."""
        if self.passed:
            return "certified: " + "; ".join(self.items[n].message for n in
                                             ("vertices_inside", "edge_crossings"))  # fmt: skip
        return "not certified: " + "; ".join(f"{i.name}: {i.message}" for i in self.failed())

    def as_dict(self) -> dict:
        """The ``certificate`` object of ``report.json`` (docs/results-format.md); its time is
        not in it (a run's report is deterministic but for its timings: ``certificate_time_s``)."""
        return {
            "passed": self.passed,
            "eps1": _plain(self.eps1),
            "eps2": _plain(self.eps2),
            "failed": [i.name for i in self.failed()],
            "items": {name: item.as_dict() for name, item in self.items.items()},
        }

    def _tables(self):
        verdict = "passed" if self.passed else "FAILED"
        rows = [
            [i.name, i.value, i.limit, "ok" if i.passed else "FAIL", i.message]
            for i in self.items.values()
        ]
        return [
            Table(
                f"Certificate: {verdict} (eps1 = {self.eps1:.4g}, eps2 = {self.eps2:.4g})",
                ("item", "value", "limit", "result", "what"),
                rows,
            )  # fmt: skip
        ]

    def __repr__(self) -> str:
        failed = ", ".join(i.name for i in self.failed())
        return f"Certificate(passed={self.passed}" + (f", failed=[{failed}])" if failed else ")")


# --- the state ------------------------------------------------------------------------------


class _State:
    """The arrays the certificate reads (the names of ``state.npz``, docs/results-format.md)."""

    def __init__(self, state: Mapping[str, np.ndarray]):
        def get(name, default=None, dtype=float):
            if name not in state:
                if default is None:
                    raise ValueError(f"state: the array {name!r} is missing")
                return np.asarray(default, dtype=dtype)
            return np.asarray(state[name], dtype=dtype)

        self.P = get("rest_positions").reshape(-1, 3)
        n = len(self.P)
        self.x = get("positions").reshape(-1, 3)
        if self.x.shape != (n, 3):
            raise ValueError(f"state: positions has shape {self.x.shape}, expected ({n}, 3)")
        self.status = get("status", dtype=np.int64)
        self.obj = get("object_index", dtype=np.int64)
        self.n_objects = int(self.obj.max()) + 1 if n else 0
        names = state.get("object_names")
        self.names = (
            [str(s) for s in names] if names is not None
            else [f"object {b}" for b in range(self.n_objects)]
        )  # fmt: skip
        self.k = np.atleast_1d(get("k"))
        self.h = np.atleast_1d(get("h", np.zeros(self.n_objects)))
        self.edges = get("internal_edges", np.zeros((0, 2)), np.int64).reshape(-1, 2)
        self.weights = get("internal_weights", np.ones(len(self.edges))).reshape(-1)
        self.faces = get("faces", np.zeros((0, 3)), np.int64).reshape(-1, 3)
        self.face_object = get("face_object", self.obj[self.faces[:, 0]], np.int64)
        self.external = get("external_input", np.zeros((n, 3))).reshape(n, 3)
        self.pairs = get("correspondences", np.zeros((0, 2)), np.int64).reshape(-1, 2)
        self.pair_weights = get("correspondence_weights", np.zeros(len(self.pairs))).reshape(-1)
        self.has_forces = "contact_forces" in state
        self.contact_vertices = get("contact_vertices", np.zeros(0), np.int64).reshape(-1)
        self.contact_forces = get("contact_forces", np.zeros(0)).reshape(-1)
        self.contact_normals = get("contact_normals", np.zeros((0, 3))).reshape(-1, 3)
        # contacts beyond one per vertex (a vertex in a crease): nodes (v, m1, m2, m3),
        # coefficients (1, -b1, -b2, -b3), normal, force
        self.extra_nodes = get("extra_contact_nodes", np.zeros((0, 4)), np.int64).reshape(-1, 4)
        self.extra_coefficients = get("extra_contact_coefficients",
                                      np.zeros((0, 4))).reshape(-1, 4)  # fmt: skip
        self.extra_normals = get("extra_contact_normals", np.zeros((0, 3))).reshape(-1, 3)
        self.extra_forces = get("extra_contact_forces", np.zeros(0)).reshape(-1)
        for name, a, shape in (
            ("status", self.status, (n,)), ("object_index", self.obj, (n,)),
            ("internal_weights", self.weights, (len(self.edges),)),
            ("correspondence_weights", self.pair_weights, (len(self.pairs),)),
            ("contact_forces", self.contact_forces, (len(self.contact_vertices),)),
            ("contact_normals", self.contact_normals, (len(self.contact_vertices), 3)),
            ("extra_contact_coefficients", self.extra_coefficients, (len(self.extra_nodes), 4)),
            ("extra_contact_normals", self.extra_normals, (len(self.extra_nodes), 3)),
            ("extra_contact_forces", self.extra_forces, (len(self.extra_nodes),)),
        ):  # fmt: skip
            if a.shape != shape:
                raise ValueError(f"state: {name} has shape {a.shape}, expected {shape}")
        if len(self.k) < self.n_objects:
            raise ValueError(f"state: k needs one entry per object ({self.n_objects})")

    def surface(self, b: int) -> tuple[np.ndarray, np.ndarray]:
        """``(node ids, faces in local ids)`` of object ``b``'s surface."""
        own = self.faces[self.face_object == b]
        ids, local = np.unique(own, return_inverse=True)
        return ids, local.reshape(-1, 3)


def _stiffness(k: float, h: float) -> np.ndarray:
    """``K`` of section 2.9, written again here: ``k / (1 - h - 2h^2) [[1-h, h, h], ...]``."""
    m = np.full((3, 3), float(h))
    np.fill_diagonal(m, 1.0 - h)
    return float(k) / (1.0 - h - 2.0 * h * h) * m


def _internal_forces(s: _State) -> np.ndarray:
    """Section 2.11 summed per node: on ``i``, ``w K (d_j - d_i)`` over its edges ``(i, j)``."""
    n = len(s.P)
    out = np.zeros((n, 3))
    if not len(s.edges):
        return out
    d = s.x - s.P
    i, j = s.edges[:, 0], s.edges[:, 1]
    w = s.weights
    adjacency = sp.coo_matrix((np.r_[w, w], (np.r_[i, j], np.r_[j, i])), shape=(n, n)).tocsr()
    pull = adjacency @ d - np.asarray(adjacency.sum(axis=1)).reshape(-1, 1) * d
    for b in range(s.n_objects):
        own = s.obj == b
        out[own] = pull[own] @ _stiffness(s.k[b], s.h[b]).T
    return out


def _contact_forces(s: _State) -> np.ndarray:
    """``+lambda n`` on each contact vertex, ``-beta_m lambda n`` on its corresponding nodes (and
    ``coefficient lambda n`` on each node of an extra contact)."""
    out = np.zeros((len(s.P), 3))
    if len(s.extra_nodes):
        on = s.extra_coefficients[:, :, None] * (s.extra_forces[:, None] * s.extra_normals)[:, None]
        np.add.at(out, s.extra_nodes.reshape(-1), on.reshape(-1, 3))
    if not len(s.contact_vertices):
        return out
    f = s.contact_forces[:, None] * s.contact_normals
    np.add.at(out, s.contact_vertices, f)
    row = np.searchsorted(s.contact_vertices, s.pairs[:, 0])
    row = np.minimum(row, len(s.contact_vertices) - 1)
    known = s.contact_vertices[row] == s.pairs[:, 0]
    np.add.at(out, s.pairs[known, 1], -s.pair_weights[known, None] * f[row[known]])
    return out


# --- the items ------------------------------------------------------------------------------


def _fixed_nodes(s: _State) -> CertificateItem:
    fixed = np.flatnonzero(s.status == 0)
    moved = np.linalg.norm(s.x[fixed] - s.P[fixed], axis=1) if len(fixed) else np.zeros(0)
    bad = fixed[moved != 0]
    worst = int(fixed[np.argmax(moved)]) if len(bad) else None
    value = float(moved.max(initial=0.0))
    message = (
        f"{len(fixed)} fixed nodes, none moved" if not len(bad)
        else f"{len(bad)} of {len(fixed)} fixed nodes moved, up to {value:.4g} (node {worst})"
    )  # fmt: skip
    where = {} if worst is None else {"node": worst, "object": s.names[int(s.obj[worst])]}
    return CertificateItem("fixed_nodes", not len(bad), value, 0.0, message, where)


def _vertices_inside(s: _State, eps1: float, meshes) -> CertificateItem:
    found = []  # (depth, vertex, object, other)
    inside_count = 0
    for b, (ids_b, faces_b) in meshes.items():
        lo, hi = s.x[ids_b].min(axis=0), s.x[ids_b].max(axis=0)
        for a, (ids_a, _) in meshes.items():
            if a == b:
                continue
            points = s.x[ids_a]
            near = np.flatnonzero(np.all((points >= lo) & (points <= hi), axis=1))
            if not len(near):
                continue
            inner = near[geometry.inside(points[near], s.x[ids_b], faces_b)]
            if not len(inner):
                continue
            inside_count += len(inner)
            depth, _ = geometry.distance_to_surface(points[inner], s.x[ids_b], faces_b)
            found.extend(zip(depth.tolist(), ids_a[inner].tolist(), [a] * len(inner),
                             [b] * len(inner), strict=True))  # fmt: skip
    found.sort(reverse=True)
    deep = [f for f in found if f[0] > eps1]
    value = found[0][0] if found else 0.0
    examples = [{"vertex": v, "object": s.names[a], "inside": s.names[b], "depth": d}
                for d, v, a, b in found[:_EXAMPLES]]  # fmt: skip
    where = examples[0] if deep else {}
    if not found:
        message = "no surface vertex inside another object"
    else:
        d, v, a, b = found[0]
        message = (
            f"{inside_count} surface vertices inside another object, {len(deep)} deeper than "
            f"eps1; deepest: vertex {v} of {s.names[a]} {d:.4g} inside {s.names[b]}"
        )
    return CertificateItem(
        "vertices_inside", not deep, value, eps1, message, where,
        {"inside": inside_count, "deeper_than_eps1": len(deep), "examples": examples},
    )  # fmt: skip


def _edge_crossings(s: _State, meshes) -> CertificateItem:
    total = 0
    examples = []
    for a, (ids_a, faces_a) in meshes.items():
        edges = geometry.surface_edges(faces_a)
        for b, (ids_b, faces_b) in meshes.items():
            if b == a:
                continue
            hits = geometry.edge_triangle_crossings(s.x[ids_a], edges, s.x[ids_b], faces_b)
            total += len(hits)
            for e, f in hits[: _EXAMPLES - len(examples)]:
                examples.append({
                    "edge": [int(ids_a[edges[e, 0]]), int(ids_a[edges[e, 1]])],
                    "object": s.names[a], "face": ids_b[faces_b[f]].tolist(),
                    "other": s.names[b],
                })  # fmt: skip
    volume = _intersection_volume(s, meshes) if total else 0.0
    if total:
        x = examples[0]
        message = (f"{total} surface edges cross another object's triangles; e.g. edge "
                   f"{x['edge'][0]}-{x['edge'][1]} of {x['object']} through the triangle "
                   f"{x['face']} of {x['other']}")  # fmt: skip
    else:
        message = "no surface edge crosses another object's triangle"
    return CertificateItem("edge_crossings", total == 0, total, 0, message,
                           examples[0] if examples else {},
                           {"examples": examples, "intersection_volume": volume})  # fmt: skip


def _intersection_volume(s: _State, meshes) -> float | None:
    """The volume shared by the deformed solids, summed over pairs (manifold3d's boolean
    intersection); None when manifold3d is missing or a deformed surface is not a valid solid
    (a torn or self-intersecting mesh has no meaningful volume)."""
    try:
        import manifold3d
    except ImportError:  # pragma: no cover - a dependency, but optional for this number
        return None
    solids = []
    for ids, local in meshes.values():
        mesh = manifold3d.Mesh64(
            vert_properties=np.ascontiguousarray(s.x[ids]),
            tri_verts=np.ascontiguousarray(local, dtype=np.uint64),
        )
        try:
            solid = manifold3d.Manifold(mesh)
        except Exception:  # manifold3d.ManifoldError: not a valid solid
            return None
        if solid.status() != manifold3d.Error.NoError or not solid.volume() > 0:
            return None
        solids.append(solid)
    total = 0.0
    for i, first in enumerate(solids):
        for second in solids[i + 1 :]:
            total += float((first ^ second).volume())
    return total if total >= 0 else None


def _free_node_force(s: _State, eps2: float, total: np.ndarray) -> CertificateItem:
    mobile = s.status != 0
    if not s.has_forces:  # the paper's transmitted contact: its load is not a force of the state
        touched = np.zeros(len(s.P), dtype=bool)
        touched[s.pairs.reshape(-1)] = True
        mobile &= ~touched
    nodes = np.flatnonzero(mobile)
    norms = np.linalg.norm(total[nodes], axis=1)
    finite = np.isfinite(norms).all()
    value = float(norms.max(initial=0.0)) if finite else math.inf
    above = int(np.count_nonzero(~(norms < eps2)))
    worst = (
        int(nodes[np.argmax(np.where(np.isfinite(norms), norms, np.inf))]) if len(nodes) else None
    )
    which = "mobile nodes" if s.has_forces else "mobile nodes not in contact"
    message = f"max |F| = {value:.4g} over {len(nodes)} {which}, {above} above eps2"
    if worst is not None and above:
        message += f" (worst: node {worst} of {s.names[int(s.obj[worst])]})"
    where = (
        {} if worst is None or not above else {"node": worst, "object": s.names[int(s.obj[worst])]}
    )
    return CertificateItem("free_node_force", above == 0 and finite, value, eps2, message, where,
                           {"over": which, "above": above})  # fmt: skip


def _third_law(s: _State, eps2: float, tolerance: float, internal, contact) -> CertificateItem:
    pairs = s.pairs
    extra, extra_share = _extra_pairs(s)
    if not len(pairs) and not len(extra):
        return CertificateItem("third_law", True, None, tolerance, "no contact", {},
                               {"pairs": []})  # fmt: skip
    v, m = pairs[:, 0], pairs[:, 1]
    lam = np.ones(len(pairs))
    if s.has_forces and len(s.contact_vertices):
        row = np.minimum(np.searchsorted(s.contact_vertices, v), len(s.contact_vertices) - 1)
        lam = np.where(s.contact_vertices[row] == v, np.abs(s.contact_forces[row]), 0.0)
    # how much of each node's contact load a pair carries
    share = np.r_[lam * np.abs(s.pair_weights), extra_share]
    v, m = np.r_[v, extra[:, 0]], np.r_[m, extra[:, 1]]
    a, b = s.obj[v], s.obj[m]
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    key = lo * max(s.n_objects, 1) + hi
    n = len(s.P)
    node_key = np.r_[v, m] * (s.n_objects**2) + np.r_[key, key]
    uniq, inverse = np.unique(node_key, return_inverse=True)
    amount = np.bincount(inverse, weights=np.r_[share, share])
    node_of, key_of = uniq // (s.n_objects**2), uniq % (s.n_objects**2)
    per_node = np.bincount(node_of, weights=amount, minlength=n)
    count = np.bincount(node_of, minlength=n)
    fraction = np.where(per_node[node_of] > 0, amount / np.where(per_node[node_of] > 0,
                        per_node[node_of], 1.0), 1.0 / np.maximum(count[node_of], 1))  # fmt: skip
    mobile = s.status[node_of] != 0
    elastic = -(internal + s.external)
    load = np.where(mobile[:, None], elastic[node_of], contact[node_of])
    comparable = s.has_forces or bool(np.all(mobile))
    entries, worst = [], None
    ok = True
    for k in np.unique(key_of):
        o1, o2 = int(k // max(s.n_objects, 1)), int(k % max(s.n_objects, 1))
        here = key_of == k
        side1 = here & (s.obj[node_of] == o1)
        side2 = here & (s.obj[node_of] == o2)
        s1 = (fraction[side1, None] * load[side1]).sum(axis=0)
        s2 = (fraction[side2, None] * load[side2]).sum(axis=0)
        nodes = int(here.sum())
        floor = nodes * eps2 / tolerance
        scale = max(float(np.linalg.norm(s1)), float(np.linalg.norm(s2)))
        relative = float(np.linalg.norm(s1 + s2)) / max(scale, floor, 1e-300)
        held = int(np.count_nonzero(~mobile[here]))
        entry = {"objects": [s.names[o1], s.names[o2]], "load": [s1.tolist(), s2.tolist()],
                 "relative": relative, "nodes": nodes, "fixed_nodes": held,
                 "comparable": bool(comparable or not held)}  # fmt: skip
        entries.append(entry)
        if not entry["comparable"]:
            continue
        if not relative <= tolerance:
            ok = False
        if worst is None or not relative <= worst["relative"]:
            worst = entry
    how = (
        "mobile contact nodes by their elastic load, fixed ones by their contact force"
        if s.has_forces
        else "mobile contact nodes by their elastic load"
    )
    if worst is None:
        message = "no pair of objects comparable (contact nodes held by supports)"
        value = None
    else:
        value = worst["relative"]
        message = (f"{worst['objects'][0]}/{worst['objects'][1]}: |S1 + S2| / max = "
                   f"{value:.3g} (|S1| = {np.linalg.norm(worst['load'][0]):.4g}, |S2| = "
                   f"{np.linalg.norm(worst['load'][1]):.4g}; {how})")  # fmt: skip
    where = {} if worst is None or ok else {"objects": worst["objects"]}
    return CertificateItem("third_law", ok, value, tolerance, message, where,
                           {"pairs": entries, "compared": how})  # fmt: skip


def _extra_pairs(s: _State) -> tuple[np.ndarray, np.ndarray]:
    """The node pairs ``(i, j)`` of the extra contacts across objects (``i`` of the object of the
    contact's first node, ``j`` of another) and the load each carries, ``lambda |c_i| |c_j|`` (a
    vertex-face contact: ``lambda beta_j``; an edge-edge one: its four cross pairs)."""
    if not len(s.extra_nodes):
        return np.zeros((0, 2), np.int64), np.zeros(0)
    first = s.obj[s.extra_nodes[:, 0]]
    i, j = np.triu_indices(4, 1)
    left, right = s.extra_nodes[:, i], s.extra_nodes[:, j]  # (k, 6)
    across = (s.obj[left] == first[:, None]) & (s.obj[right] != first[:, None])
    load = (np.abs(s.extra_forces)[:, None] * np.abs(s.extra_coefficients[:, i])
            * np.abs(s.extra_coefficients[:, j]))  # fmt: skip
    rows = np.nonzero(across)
    return np.stack([left[rows], right[rows]], axis=1), load[rows]


def _not_evaluated(name: str, why: str, limit) -> CertificateItem:
    return CertificateItem(name, False, None, limit, f"not evaluated: {why}", {}, {}, False)


def certify(
    state: Mapping[str, np.ndarray],
    eps1: float,
    eps2: float,
    *,
    third_law_tolerance: float = THIRD_LAW_TOLERANCE,
    skip_geometry: str | None = None,
) -> Certificate:
    """Judge a final state (the arrays of ``state.npz``) against ``eps1`` and ``eps2``.

    Parameters
    ----------
    state : mapping of str to ndarray
        ``rest_positions``, ``positions`` (n, 3), ``status``, ``object_index`` (n,), ``faces``
        (f, 3), ``face_object`` (f,), ``k``, ``h`` (objects,), ``internal_edges`` (e, 2),
        ``internal_weights`` (e,), ``external_input`` (n, 3), ``correspondences`` (r, 2) with
        ``correspondence_weights`` (r,), and for contact forces ``contact_vertices``,
        ``contact_forces``, ``contact_normals``.
    eps1, eps2 : float
        The run's thresholds on penetration and on the force (section 2.12).
    third_law_tolerance : float
        The relative mismatch allowed between the two sides of a contact.
    skip_geometry : str, optional
        A reason not to run the inside and crossing tests (a diverged run's meshes are torn
        apart: testing them costs without telling anything); those items then fail as "not
        evaluated" with the reason. So they do when a surface is not closed and consistently
        oriented (inside it has no meaning).

    Returns
    -------
    Certificate

    Examples
    --------
    Two unit cubes of one object each, far apart and at rest, certify:

    >>> import numpy as np, trimesh
    >>> from dynnet.certificate import certify
    >>> box = trimesh.creation.box()
    >>> v, f = np.asarray(box.vertices), np.asarray(box.faces)
    >>> state = {"rest_positions": np.r_[v, v + 3], "positions": np.r_[v, v + 3],
    ...          "status": np.ones(16, int), "object_index": np.repeat([0, 1], 8),
    ...          "faces": np.r_[f, f + 8], "face_object": np.repeat([0, 1], 12),
    ...          "k": np.ones(2)}
    >>> certify(state, eps1=0.01, eps2=0.001).passed
    True
    >>> state["positions"] = np.r_[v, v + 0.9]  # the second cube now overlaps the first
    >>> print(certify(state, eps1=0.01, eps2=0.001).summary())  # doctest: +ELLIPSIS
    not certified: vertices_inside: ... edge_crossings: ...
    """
    started = time.perf_counter()
    s = _State(state)
    items: dict[str, CertificateItem] = {"fixed_nodes": _fixed_nodes(s)}
    finite = bool(np.isfinite(s.x).all())
    meshes = {}
    open_surfaces = []
    if finite and skip_geometry is None:
        for b in range(s.n_objects):
            ids, local = s.surface(b)
            if len(local):
                try:
                    geometry.check_closed(local)
                except ValueError as error:
                    open_surfaces.append(f"the surface of {s.names[b]} is not closed ({error})")
                meshes[b] = (ids, local)
    if open_surfaces:  # inside an open surface has no meaning
        skip_geometry = "; ".join(open_surfaces)
    if not finite or skip_geometry is not None:
        why = "the positions are not finite" if not finite else skip_geometry
        items["vertices_inside"] = _not_evaluated("vertices_inside", why, eps1)
        items["edge_crossings"] = _not_evaluated("edge_crossings", why, 0)
    else:
        items["vertices_inside"] = _vertices_inside(s, eps1, meshes)
        items["edge_crossings"] = _edge_crossings(s, meshes)
    internal = _internal_forces(s)
    contact = _contact_forces(s)
    total = internal + contact + s.external
    items["free_node_force"] = _free_node_force(s, eps2, total)
    items["third_law"] = _third_law(s, eps2, third_law_tolerance, internal, contact)
    return Certificate(items, float(eps1), float(eps2), time.perf_counter() - started)
