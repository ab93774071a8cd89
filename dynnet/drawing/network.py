"""The network of sections 2.3-2.6 as a graph figure: internal edges, the active external edges
(omega = 1), fixed / mobile / in-contact / penetrating nodes, laid out from the 3D positions or
by a networkx layout; the neighbourhood of one node to a given depth; labels with the nodes' chi
values."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from dynnet.drawing._canvas import VIEW, as_results, new_axes, object_colour
from dynnet.errors import InputError
from dynnet.files.export import node_state
from dynnet.network import DynamicNetwork
from dynnet.vocabulary import legend as _legend

__all__ = ["LAYOUTS", "NetworkDrawing", "draw_network", "network_graph", "project"]

#: the projections of the 3D positions onto a coordinate plane
PLANES = {"xz": (0, 2), "xy": (0, 1), "yz": (1, 2)}
#: networkx layouts by name (``networkx.<name>_layout``); ``spring`` is seeded
NX_LAYOUTS = ("spring", "kamada_kawai", "spectral", "circular", "shell")
LAYOUTS = (*PLANES, "view", *NX_LAYOUTS)
#: node kinds in drawing order (a node is drawn as the last that applies): marker, size factor,
#: face colour (None: the object's colour), edge colour. "in contact": chi2 non-empty;
#: "penetrating": deeper than eps1 inside another object (dynnet.vocabulary's words)
NODE_STYLES = {
    "fixed": ("s", 1.0, "#9a9a9a", "none"),
    "mobile": ("o", 1.0, None, "none"),
    "in contact": ("^", 2.0, None, "black"),
    "penetrating": ("X", 3.0, None, "#e41a1c"),
}


def _state(data) -> dict:
    """The arrays the graph is built from, of a DynamicNetwork or of a run's results."""
    if isinstance(data, DynamicNetwork):
        corr = data.correspondences()
        return {
            "rest_positions": np.asarray(data.rest_positions, dtype=float),
            "positions": data.positions().reshape(-1, 3),
            "status": np.asarray(data.status),
            "object_index": np.asarray(data.object_index),
            "names": tuple(data.names),
            "internal_edges": np.asarray(data.internal_edges).reshape(-1, 2),
            "correspondences": np.asarray(corr.pairs()).reshape(-1, 2),
            "chi3": data._counters(),  # without building the network's graph
            "depth": np.full(len(data.status), np.nan),
            "eps1": None,
        }
    res = as_results(data)
    return {
        "rest_positions": res.rest_positions,
        "positions": res.positions,
        "status": res["status"],
        "object_index": res["object_index"],
        "names": res.names,
        "internal_edges": res["internal_edges"].reshape(-1, 2),
        "correspondences": res["correspondences"].reshape(-1, 2),
        "chi3": res["chi3"],
        "depth": node_state(res.arrays)["depth"],
        "eps1": res.report.get("eps1"),
    }


def network_graph(data, which: str = "after"):
    """The network as an undirected :class:`networkx.Graph`, one edge per connected pair.

    Internal edges exist in both directions (2.4.1) and an external edge ``w -> v`` exists when
    ``w`` is in ``chi2(v)`` (2.4.2, omega = 1); each pair is one edge here, with ``kind``
    ``"internal"`` or ``"external"`` (an external one with ``directed``, 1 or 2: how many of the
    directed edges ``w -> v``, ``v -> w`` it stands for). Node attributes: ``object``,
    ``status`` (1 mobile, 0 fixed), ``in_contact`` (``chi2`` non-empty), ``depth`` (the depth
    every output shows, :func:`dynnet.files.export.node_state`; NaN for a network not run),
    ``penetrating`` (depth above the run's eps1), ``position`` (``P`` for ``which="before"``,
    ``chi1`` for ``"after"``), ``chi1``, ``chi2`` (sorted tuple) and ``chi3``.

    Parameters
    ----------
    data : DynamicNetwork, Results, RunResult or results directory
    which : {"before", "after"}
    """
    import networkx as nx

    if which not in ("before", "after"):
        raise ValueError(f"which = {which!r}: must be 'before' or 'after'")
    s = _state(data)
    n = len(s["status"])
    chi2: dict[int, list[int]] = {}
    for v, w in s["correspondences"]:
        chi2.setdefault(int(v), []).append(int(w))
    where = s["rest_positions"] if which == "before" else s["positions"]
    depth, eps1 = s["depth"], s["eps1"]
    deep = np.zeros(n, dtype=bool) if eps1 is None else np.nan_to_num(depth, nan=0.0) > eps1
    graph = nx.Graph()
    graph.add_nodes_from(
        (i, {"object": int(s["object_index"][i]), "status": int(s["status"][i]),
             "in_contact": i in chi2, "depth": float(depth[i]), "penetrating": bool(deep[i]),
             "position": where[i], "chi1": s["positions"][i],
             "chi2": tuple(sorted(chi2.get(i, ()))), "chi3": int(s["chi3"][i])})
        for i in range(n)
    )  # fmt: skip
    graph.add_edges_from(((int(a), int(b)) for a, b in s["internal_edges"]), kind="internal")
    for v, w in s["correspondences"].tolist():  # directed: w -> v and v -> w share a line here
        if graph.has_edge(w, v):
            graph.edges[w, v]["directed"] += 1
        else:
            graph.add_edge(w, v, kind="external", directed=1)
    graph.graph["names"] = s["names"]
    return graph


def project(points: np.ndarray, view=VIEW) -> np.ndarray:
    """``(n, 3)`` points onto the screen plane of a 3D view ``(elevation, azimuth)`` in degrees
    (matplotlib's convention): ``(n, 2)`` right / up coordinates."""
    elevation, azimuth = np.radians(view[0]), np.radians(view[1])
    right = np.array([-np.sin(azimuth), np.cos(azimuth), 0.0])
    up = np.array([-np.sin(elevation) * np.cos(azimuth), -np.sin(elevation) * np.sin(azimuth),
                   np.cos(elevation)])  # fmt: skip
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    return np.stack((points @ right, points @ up), axis=1)


def _layout(graph, layout, view, seed) -> dict:
    import networkx as nx

    nodes = list(graph.nodes)
    if isinstance(layout, Mapping):
        missing = [i for i in nodes if i not in layout]
        if missing:
            raise InputError(f"layout: no position for node(s) {missing[:5]}")
        return {i: np.asarray(layout[i], dtype=float)[:2] for i in nodes}
    points = np.array([graph.nodes[i]["position"] for i in nodes]).reshape(-1, 3)
    if layout in PLANES:
        flat = points[:, list(PLANES[layout])]
    elif layout == "view":
        flat = project(points, view)
    elif layout in NX_LAYOUTS:
        if layout == "spring":
            return nx.spring_layout(graph, seed=seed)
        return getattr(nx, f"{layout}_layout")(graph)
    else:
        raise InputError(f"layout = {layout!r}: unknown; use one of {', '.join(LAYOUTS)} or a "
                         "mapping node -> (x, y)")  # fmt: skip
    return dict(zip(nodes, flat, strict=True))


def _label(attrs: dict, i: int, labels) -> str:
    if labels == "id":
        return str(i)
    x, y, z = attrs["chi1"]
    chi2 = "{" + ", ".join(map(str, attrs["chi2"])) + "}"
    return f"{i}\nchi1=({x:.3g}, {y:.3g}, {z:.3g})\nchi2={chi2}\nchi3={attrs['chi3']}"


@dataclass
class NetworkDrawing:
    """What :func:`draw_network` drew.

    ``graph`` is the drawn graph (the whole network or the neighbourhood), ``positions`` the
    layout ``{node: (x, y)}``; ``internal`` and ``external`` are LineCollections with one segment
    per edge of that kind in ``graph``; ``nodes`` maps each kind of :data:`NODE_STYLES` to its
    PathCollection (one point per node of that kind); ``labels`` the Text artists.
    """

    ax: object
    graph: object
    positions: dict
    internal: object
    external: object
    nodes: dict = field(default_factory=dict)
    labels: list = field(default_factory=list)
    legend: object = None


def draw_network(
    data, ax=None, *, layout="xz", which: str = "after", node: int | None = None,
    depth: int = 1, labels=False, view=VIEW, seed: int = 0, node_size: float | None = None,
    legend: bool = True,
):  # fmt: skip
    """The network as a graph: internal edges in the object's colour, active external edges in
    black, fixed nodes grey squares, mobile nodes dots in the object's colour, nodes in contact
    (``chi2`` non-empty) triangles edged black, penetrating nodes (deeper than eps1 inside
    another object) crosses edged red. The title counts the active external edges as
    report.json does: one per ``w`` in ``chi2(v)`` (a pair joined both ways is one segment).

    Parameters
    ----------
    data : DynamicNetwork, Results, RunResult or results directory
    ax : matplotlib Axes, optional
    layout : str or mapping
        ``"xz"``, ``"xy"``, ``"yz"``: the 3D positions projected onto that plane; ``"view"``:
        onto the screen of the 3D ``view``; ``"spring"`` (seeded by ``seed``),
        ``"kamada_kawai"``, ``"spectral"``, ``"circular"``, ``"shell"``: networkx layouts (for
        neighbourhoods: they cost O(n^2)); or a mapping ``node -> (x, y)``.
    which : {"before", "after"}
        Positions ``P`` or final ``chi1`` (for the projections) and the title; the external
        edges and the penetrating nodes are those of the saved (final) state either way.
    node, depth : int, optional
        Draw only the neighbourhood of ``node``: the nodes within ``depth`` edges of it
        (:func:`networkx.ego_graph`), and the edges among them.
    labels : False, "id" or "chi"
        Label the nodes with their id, or with id, ``chi1``, ``chi2`` and ``chi3``.
    view : (elevation, azimuth)
        For ``layout="view"``.
    node_size : float, optional
        Marker area (points^2); default from the number of nodes drawn.

    Returns
    -------
    NetworkDrawing
    """
    import networkx as nx
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D

    if labels not in (False, None, "id", "chi"):
        raise InputError(f"labels = {labels!r}: must be False, 'id' or 'chi'")
    graph = network_graph(data, which)
    names = graph.graph["names"]
    if node is not None:
        if node not in graph:
            raise InputError(f"node = {node!r}: no such node (ids 0..{len(graph) - 1})")
        if int(depth) < 0:
            raise InputError(f"depth = {depth!r}: must be >= 0")
        graph = nx.ego_graph(graph, node, radius=int(depth))
    if ax is None:
        _, ax = new_axes()
    where = _layout(graph, layout, view, seed)
    drawing = NetworkDrawing(ax=ax, graph=graph, positions=where, internal=None, external=None)
    thin = 0.25 if graph.number_of_edges() > 2000 else 0.6
    for kind, colour_of, width, order in (("internal", object_colour, thin, 1),
                                          ("external", lambda b: "black", 1.2, 2)):  # fmt: skip
        pairs = [(a, b) for a, b, k in graph.edges(data="kind") if k == kind]
        segments = np.array([(where[a], where[b]) for a, b in pairs]).reshape(-1, 2, 2)
        colours = [colour_of(graph.nodes[a]["object"]) for a, _ in pairs]
        lines = LineCollection(segments, colors=colours or "black", linewidths=width,
                               alpha=0.45 if kind == "internal" else 0.9, zorder=order)  # fmt: skip
        ax.add_collection(lines)
        setattr(drawing, kind, lines)
    size = node_size if node_size is not None else float(np.clip(3000.0 / max(len(graph), 1),
                                                                 6.0, 60.0))  # fmt: skip
    for kind, (marker, factor, colour, edge) in NODE_STYLES.items():
        chosen = [i for i, a in graph.nodes(data=True) if _kind(a) == kind]
        xy = np.array([where[i] for i in chosen]).reshape(-1, 2)
        face = colour or [object_colour(graph.nodes[i]["object"]) for i in chosen] or "black"
        drawing.nodes[kind] = ax.scatter(xy[:, 0], xy[:, 1], s=size * factor, marker=marker,
                                         c=face, edgecolors=edge, linewidths=1.0,
                                         zorder=3)  # fmt: skip
    if labels:
        drawing.labels = [ax.annotate(_label(graph.nodes[i], i, labels), where[i], fontsize=6,
                                      xytext=(3, 3), textcoords="offset points", zorder=4)
                          for i in graph.nodes]  # fmt: skip
    if node is not None:
        ax.scatter(*where[node], s=size * 6, facecolors="none", edgecolors="black", zorder=4,
                   linewidths=1.2)  # fmt: skip
    ax.autoscale_view()
    if isinstance(layout, str) and (layout in PLANES or layout == "view"):
        ax.set_aspect("equal", adjustable="datalim")
        if layout in PLANES:
            ax.set_xlabel(layout[0])
            ax.set_ylabel(layout[1])
    else:
        ax.set_xticks([])
        ax.set_yticks([])
    internal = sum(1 for *_, x in graph.edges(data="kind") if x == "internal")
    # the active external edges of section 2.4.2 (report.json's count), not the lines
    external = sum(a.get("directed", 0) for *_, a in graph.edges(data=True))
    what = (f"neighbourhood of node {node} to depth {depth}" if node is not None
            else f"network {which}")  # fmt: skip
    ax.set_title(f"{what}\n{len(graph)} nodes, {internal} internal and {external} active "
                 "external edges")  # fmt: skip
    if legend:
        handles = [Line2D([], [], color=object_colour(b), lw=1.5, label=f"internal ({name})")
                   for b, name in enumerate(names)]  # fmt: skip
        handles.append(Line2D([], [], color="black", lw=1.5, label="external (omega = 1)"))
        handles += [Line2D([], [], linestyle="none", marker=m, markersize=6,
                           markerfacecolor=c or "white",
                           markeredgecolor="black" if e == "none" else e,
                           label=f"{_legend(kind)}: {len(drawing.nodes[kind].get_offsets())}")
                    for kind, (m, _, c, e) in NODE_STYLES.items()]  # fmt: skip
        drawing.legend = ax.legend(handles=handles, loc="upper left", fontsize="small",
                                   bbox_to_anchor=(1.01, 1.0))  # fmt: skip
    return drawing


def _kind(attrs: dict) -> str:
    if attrs["penetrating"]:
        return "penetrating"
    if attrs["in_contact"]:
        return "in contact"
    return "mobile" if attrs["status"] else "fixed"
