"""Exports: the network as GraphML / GEXF, the meshes as PLY / OBJ / GLB, the trace as CSV, and
for ParaView / pyvista the objects with their state and the rounds as VTU + PVD, the network's
edges with their signals as VTU lines (:mod:`dynnet.files.vtk_export`).

The graph is the paper's directed network (section 2.4) in its current state: one node per vertex
with its state as attributes, internal edges in both directions (2.4.1) and the external edges
``v_m -> v_n`` for every ``v_m`` in ``chi2(v_n)`` (2.4.2, the edges with ``omega = 1``). Attribute
values are plain ``int`` / ``float`` / ``str`` (never numpy types or None), so networkx reads them
back unchanged and Gephi opens the files.

Examples
--------
>>> import networkx as nx, dynnet
>>> from dynnet.testing.scenes import two_boxes
>>> net = dynnet.DynamicNetwork.from_meshes(two_boxes())
>>> graph = network_graph(net)
>>> sorted(graph.nodes[0])
['chi2_count', 'chi3', 'contact_force', 'depth', 'object', 'object_name', 'rest_x', 'rest_y', \
'rest_z', 'status', 'x', 'y', 'z']
>>> graph.edges[0, 1]
{'kind': 'internal', 'weight': 1.0}

numpy and networkx are imported where they are used: the command's parser reads :data:`FORMATS`.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

from dynnet.errors import InputError
from dynnet.files.atomic import write_atomically
from dynnet.files.per_node import node_state

if TYPE_CHECKING:
    import networkx as nx
    import numpy as np

__all__ = [
    "FORMATS", "MESH_FORMATS", "VTK_FORMATS", "export", "node_state", "network_graph",
    "write_meshes",
]  # fmt: skip

#: the graph formats and their writers' file suffixes
GRAPH_FORMATS = {"graphml": ".graphml", "gexf": ".gexf"}
#: the mesh formats (trimesh's exporters)
MESH_FORMATS = ("ply", "obj", "glb")
#: the VTK formats (:mod:`dynnet.files.vtk_export`, through meshio)
VTK_FORMATS = ("vtu", "vtk-graph")
FORMATS = (*GRAPH_FORMATS, *MESH_FORMATS, "csv", *VTK_FORMATS)


def _arrays(source) -> dict[str, np.ndarray]:
    """The state arrays (``state.npz``'s names) of a network, a Results or a results directory."""
    from dynnet.files.run_files import RunFiles, network_arrays, read_run_files
    from dynnet.network import DynamicNetwork

    if isinstance(source, DynamicNetwork):
        return network_arrays(source)
    if isinstance(source, RunFiles):
        return source.arrays
    if isinstance(source, (str, os.PathLike)):
        return read_run_files(source).arrays
    raise TypeError(f"source: {type(source).__name__} is not a DynamicNetwork, Results or a "
                    "results directory")  # fmt: skip


def network_graph(source, *, gephi: bool = False) -> nx.DiGraph:
    """The network as a :class:`networkx.DiGraph` with plain attributes (see the module notes).

    ``source`` is a :class:`~dynnet.DynamicNetwork` (its current state), a
    :class:`~dynnet.files.results.Results` or a results directory (the saved final state). ``gephi``
    adds Gephi's ``viz`` position (GEXF only: GraphML has no nested attributes).
    """
    import networkx as nx

    a = _arrays(source)
    state = node_state(a)
    names = [str(x) for x in a["object_names"]]
    graph = nx.DiGraph()
    columns = {
        "x": a["positions"][:, 0], "y": a["positions"][:, 1], "z": a["positions"][:, 2],
        "rest_x": a["rest_positions"][:, 0], "rest_y": a["rest_positions"][:, 1],
        "rest_z": a["rest_positions"][:, 2], "status": a["status"], "object": a["object_index"],
        "chi2_count": state["chi2_count"], "chi3": a["chi3"], "depth": state["depth"],
        "contact_force": state["contact_force"],
    }  # fmt: skip
    plain = {name: values.tolist() for name, values in columns.items()}
    for i in range(len(a["positions"])):
        attributes = {name: values[i] for name, values in plain.items()}
        attributes["object_name"] = names[attributes["object"]]
        if gephi:
            attributes["viz"] = {"position": {"x": attributes["x"], "y": attributes["y"],
                                              "z": attributes["z"]}}  # fmt: skip
        graph.add_node(i, **attributes)
    for (u, v), w in zip(a["internal_edges"].tolist(), a["internal_weights"].tolist(),
                         strict=True):  # fmt: skip
        graph.add_edge(u, v, kind="internal", weight=w)
        graph.add_edge(v, u, kind="internal", weight=w)
    for (v, m), w in zip(a["correspondences"].tolist(), a["correspondence_weights"].tolist(),
                         strict=True):  # fmt: skip
        graph.add_edge(m, v, kind="external", weight=w)
    return graph


def write_meshes(source, directory: str | os.PathLike, format: str = "ply") -> list[Path]:
    """Each object's surface at rest and deformed, ``<name>-before.<format>`` and
    ``<name>-after.<format>`` (trimesh's exporters), each file written atomically."""
    import trimesh

    from dynnet.files.run_files import _object_meshes, mesh_file_name

    if format not in MESH_FORMATS:
        raise InputError(f"format = {format!r}: a mesh format is one of {MESH_FORMATS}")
    a = _arrays(source)
    written = []
    for name, (ids, local) in _object_meshes(a, [str(x) for x in a["object_names"]]).items():
        if not len(local):
            continue
        stem = mesh_file_name(name)[: -len(".ply")]
        for when, key in (("before", "rest_positions"), ("after", "positions")):
            mesh = trimesh.Trimesh(a[key][ids], local, process=False)
            path = Path(directory) / f"{stem}-{when}.{format}"
            written.append(write_atomically(path, lambda p, m=mesh: m.export(p)))
    return written


def export(directory: str | os.PathLike, format: str, out: str | os.PathLike | None = None,
           *, progress=None):  # fmt: skip
    """Export a results directory: ``graphml`` / ``gexf`` (one file, default
    ``DIR/network.<format>``), ``ply`` / ``obj`` / ``glb`` (two files per object into ``out``,
    default ``DIR/meshes``), ``csv`` (the trace, default ``DIR/trace.csv``), ``vtu`` (one file
    per object and, with a trace, the rounds and ``rounds.pvd``, into ``out``, default
    ``DIR/vtk``) or ``vtk-graph`` (the edges as lines, default ``DIR/network-graph.vtu``).
    ``progress(done, total)`` is called after each file of ``vtu``. Returns the paths
    written."""
    import networkx as nx

    from dynnet.files.run_files import read_run_files

    if format not in FORMATS:
        raise InputError(f"format = {format!r}: must be one of {', '.join(FORMATS)}")
    directory = Path(directory)
    if format in VTK_FORMATS:
        from dynnet.files import vtk_export

        if format == "vtu":
            return vtk_export.write_vtu(directory, out, progress=progress)
        return [vtk_export.write_graph(directory, out)]
    results = read_run_files(directory)
    if format in GRAPH_FORMATS:
        path = Path(out) if out is not None else directory / f"network{GRAPH_FORMATS[format]}"
        graph = network_graph(results, gephi=format == "gexf")
        writer = nx.write_graphml if format == "graphml" else nx.write_gexf
        return [write_atomically(path, lambda p: writer(graph, p))]
    if format == "csv":
        path = Path(out) if out is not None else directory / "trace.csv"
        return [results.trace.to_csv(path)]
    return write_meshes(results, Path(out) if out is not None else directory / "meshes", format)
