"""A run at a glance, to find the nodes worth inspecting (`dynnet inspect DIR` without `--node`).

:func:`summarize` reads a results directory's arrays (``state.npz``, docs/results-format.md) and
returns a :class:`RunSummary`: the objects with their node id ranges, the nodes in contact (a
non-empty ``chi2``), the nodes carrying the largest contact forces and the deepest ones (the
depth every output shows, :func:`dynnet.files.export.node_state`). :func:`check_node` refuses a node
id that is not in the run, naming the valid ranges.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dynnet.errors import InputError
from dynnet.files.export import node_state
from dynnet.inspection import Inspectable, Table

__all__ = ["RunSummary", "check_node", "node_ranges", "summarize"]

#: Nodes listed per ranking.
TOP = 10


def node_ranges(arrays) -> list[tuple[str, int, int]]:
    """``(object name, first id, last id)`` per object (node ids are grouped by object)."""
    index = np.asarray(arrays["object_index"])
    names = [str(n) for n in arrays["object_names"]]
    out = []
    for b, name in enumerate(names):
        ids = np.flatnonzero(index == b)
        if len(ids):
            out.append((name, int(ids[0]), int(ids[-1])))
    return out


def check_node(arrays, node: int, what: str = "--node") -> int:
    """``node`` if it is a node id of the run, else :class:`~dynnet.errors.InputError` naming
    the valid range and each object's."""
    n = len(arrays["object_index"])
    if not isinstance(node, (int, np.integer)) or not 0 <= int(node) < n:
        ranges = ", ".join(f"{name} {a}..{b}" for name, a, b in node_ranges(arrays))
        raise InputError(f"{what} {node}: not a node of this run: ids 0..{n - 1} ({ranges})")
    return int(node)


@dataclass
class RunSummary(Inspectable):
    """Objects with their id ranges, contact nodes, the most loaded and the deepest nodes."""

    objects: list[tuple]
    contact_nodes: np.ndarray
    loaded: list[tuple]
    deepest: list[tuple]
    status: str

    def _tables(self):
        objects = Table(
            f"objects (status {self.status})",
            ("object", "node ids", "nodes", "surface vertices", "fixed", "in contact"),
            [list(row) for row in self.objects],
        )
        loaded = Table(
            f"the {len(self.loaded)} nodes with the largest contact force",
            ("node", "object", "contact force lambda", "gap", "P (rest)"),
            [list(row) for row in self.loaded],
            [] if self.loaded else ["no contact force in this state (the paper's contact)"],
        )
        deepest = Table(
            f"the {len(self.deepest)} deepest nodes",
            ("node", "object", "depth", "P (rest)"),
            [list(row) for row in self.deepest],
            [] if self.deepest else ["no node inside another object (depth 0 everywhere)"],
        )
        listed = ", ".join(str(int(v)) for v in self.contact_nodes[:30])
        more = "" if len(self.contact_nodes) <= 30 else f", ... ({len(self.contact_nodes)})"
        contacts = Table("nodes in contact (non-empty chi2)", ("ids",), [[listed + more or "-"]])
        return [objects, contacts, loaded, deepest]


def summarize(results) -> RunSummary:
    """The :class:`RunSummary` of a :class:`dynnet.files.results.Results` (or its ``arrays``)."""
    arrays = getattr(results, "arrays", results)
    report = getattr(results, "report", {})
    names = [str(n) for n in arrays["object_names"]]
    index = np.asarray(arrays["object_index"])
    status = np.asarray(arrays["status"])
    surface = np.asarray(arrays.get("surface", np.ones(len(index), dtype=bool)))
    pairs = np.asarray(arrays.get("correspondences", np.zeros((0, 2)))).reshape(-1, 2)
    contact_nodes = np.unique(pairs[:, 0]).astype(np.int64)
    P = np.asarray(arrays["rest_positions"])
    objects = []
    for name, first, last in node_ranges(arrays):
        own = index == names.index(name)
        objects.append((name, f"{first}..{last}", int(own.sum()), int((own & surface).sum()),
                        int((own & (status == 0)).sum()),
                        int(np.isin(contact_nodes, np.flatnonzero(own)).sum())))  # fmt: skip
    vertices = np.asarray(arrays.get("contact_vertices", np.zeros(0)), dtype=np.int64)
    forces = np.asarray(arrays.get("contact_forces", np.zeros(0)), dtype=float)
    gaps = np.asarray(arrays.get("correspondence_gaps", np.zeros(0)), dtype=float)
    if len(gaps) != len(vertices):
        gaps = np.full(len(vertices), np.nan)
    loaded = []
    for k in np.argsort(-forces, kind="stable")[:TOP]:
        if forces[k] > 0:
            v = int(vertices[k])
            loaded.append((v, names[index[v]], float(forces[k]), float(gaps[k]), P[v]))
    depth = node_state(arrays)["depth"]
    deepest = [(int(v), names[index[v]], float(depth[v]), P[v])
               for v in np.argsort(-depth, kind="stable")[:TOP] if depth[v] > 0]  # fmt: skip
    return RunSummary(objects, contact_nodes, loaded, deepest, str(report.get("status", "-")))
