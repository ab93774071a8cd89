"""ParaView / pyvista files of a run (VTK XML through meshio): the objects with their nodes' state,
the rounds of the trace as a time series, and the network's edges with their signals.

* :func:`write_vtu`: one ``<name>.vtu`` per object (an unstructured grid: the object's nodes as
  points, its surface triangles, its interior points as vertex cells) with the final state as
  point data, :data:`POINT_FIELDS`; with a trace of all nodes also one file per object and
  traced round under ``rounds/`` and ``rounds.pvd``, the time series ParaView opens (time =
  round, one part per object).
* :func:`write_graph`: the network (section 2.4) as lines, one per internal edge and one per
  external edge ``v_m -> v_n`` with ``v_m`` in ``chi2(v_n)`` (omega = 1), with the edges' signals
  (section 2.11, the force on ``v_n``) as cell data, :data:`CELL_FIELDS`, and the nodes' state as
  point data.

The signals are the output functions of :mod:`dynnet.formulas` on the saved final state, under
the run's contact model (``report.json``'s ``options.contact``): the paper's transmitted force
or the converging mode's contact forces. ``force`` is their sum on each node plus ``s(v,in)``,
the total force of section 2.9 that the next transition would use.

Examples
--------
>>> import tempfile, pathlib, meshio, dynnet
>>> from dynnet.testing.scenes import two_boxes
>>> from dynnet.files.results import write_results
>>> result = dynnet.run(dynnet.DynamicNetwork.from_meshes(two_boxes()), engine="vectorized")
>>> run_dir = write_results(result, None, pathlib.Path(tempfile.mkdtemp()) / "run", 0.0,
...                         figures=False)
>>> files = write_vtu(run_dir)
>>> [f.name for f in files]
['lower.vtu', 'upper.vtu']
>>> sorted(meshio.read(files[0]).point_data) == sorted(POINT_FIELDS)
True
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from dynnet import formulas
from dynnet.collision.base import Correspondences
from dynnet.contact.force import forces_on_nodes
from dynnet.contact.transmitted import TransmittedContact, transmission_shares
from dynnet.errors import InputError
from dynnet.files.atomic import write_atomically
from dynnet.files.per_node import node_state
from dynnet.files.run_files import REPORT, TRACE_FILE, mesh_file_name, read_run_files
from dynnet.files.trace import Trace
from dynnet.solve.modes import resolve

__all__ = [
    "CELL_FIELDS", "GRAPH_FILE", "POINT_FIELDS", "SERIES_FILE", "VTU_DIR", "edge_signals",
    "node_fields", "series_trace", "write_graph", "write_vtu",
]  # fmt: skip

#: the point data of every object file: name -> (components, meaning)
POINT_FIELDS = {
    "displacement": (3, "chi1 - P"),
    "chi1": (3, "the position (section 2.6)"),
    "status": (1, "1 mobile, 0 fixed (section 2.5)"),
    "chi3": (1, "rounds the node was updated (section 2.6)"),
    "chi2_count": (1, "#chi2: the number of corresponding vertices (section 2.6)"),
    "contact_force": (1, "lambda, the contact force the node carries (converging mode; 0 else)"),
    "force": (3, "s(v,in) + the signals toward the node (section 2.9)"),
    "depth": (1, "penetration depth (section 2.12), 0 where not penetrating"),
    "object": (1, "the object index"),
    "node_id": (1, "the node's id in the network"),
}
#: the cell data of the network's lines
CELL_FIELDS = {
    "kind": (1, "0 internal edge (2.4.1), 1 external edge (2.4.2)"),
    "source": (1, "v_m, the node the signal comes from"),
    "target": (1, "v_n, the node the signal acts on"),
    "signal": (3, "s(e), the force on the target (section 2.11)"),
    "signal_magnitude": (1, "|s(e)|"),
    "weight": (1, "internal: (1/2)^(Status Status); external: the weight of v_m in chi2(v_n)"),
}
#: where :func:`write_vtu` writes by default (inside the results directory)
VTU_DIR = "vtk"
#: the time series of the traced rounds, beside the object files
SERIES_FILE = "rounds.pvd"
#: :func:`write_graph`'s default file (inside the results directory)
GRAPH_FILE = "network-graph.vtu"


def _correspondences(arrays):
    """The saved ``chi2`` (``correspondences`` pairs, sorted by vertex) as
    :class:`~dynnet.collision.base.Correspondences` rows."""

    pairs = arrays["correspondences"].reshape(-1, 2)
    vertices, counts = np.unique(pairs[:, 0], return_counts=True)
    offsets = np.concatenate(([0], np.cumsum(counts))).astype(np.int64)
    normals = arrays.get("contact_normals")
    return Correspondences(vertices.astype(np.int64), offsets, pairs[:, 1].astype(np.int64),
                           arrays["correspondence_weights"].astype(float),
                           normals=None if normals is None else normals.reshape(-1, 3))  # fmt: skip


def _contact_model(report: dict) -> tuple[str, str]:
    """``(contact, split)`` of the run: its options, else its mode's."""

    options = report.get("options") or {}
    if "contact" not in options:
        options = resolve(report.get("mode", "paper"), options)
    return options.get("contact", "transmitted"), options.get("split", "paper")


def edge_signals(arrays, report) -> dict[str, np.ndarray]:
    """Every edge's signal in the saved state, per line of :func:`write_graph`: the arrays of
    :data:`CELL_FIELDS` plus ``lines`` ``(E, 2)`` (source, target) and ``force`` ``(N, 3)``,
    the total force on every node.

    Internal edges are listed once, ``(i, j)`` with ``i < j``: the signal on ``j``; the edge
    ``j -> i`` carries its negative (one object, one ``K``). External edges are listed per
    entry of ``chi2``, ``v_m -> v_n``."""

    n = len(arrays["positions"])
    d = arrays["positions"] - arrays["rest_positions"]
    edges = arrays["internal_edges"].reshape(-1, 2)
    weights = arrays["internal_weights"]
    internal = np.zeros((len(edges), 3))
    edge_object = arrays["object_index"][edges[:, 1]]
    for obj, (k, h) in enumerate(zip(arrays["k"], arrays["h"], strict=True)):
        rows = edge_object == obj
        internal[rows] = formulas.internal_signal(formulas.stiffness_matrix(k, h), weights[rows],
                                                  d[edges[rows, 0]], d[edges[rows, 1]])  # fmt: skip
    internal_force = np.zeros((n, 3))
    np.add.at(internal_force, edges[:, 1], internal)
    np.add.at(internal_force, edges[:, 0], -internal)
    corr = _correspondences(arrays)
    contact, split = _contact_model(report)
    sources = corr.targets
    targets = corr.vertices[corr.rows]
    if contact == "force" and "contact_forces" in arrays:
        lam = arrays["contact_forces"][corr.rows]
        external = formulas.contact_signal(corr.weights, lam, corr.normals[corr.rows])
        external_force = forces_on_nodes(n, corr, arrays["contact_forces"])
    else:
        numerator, divisor, _ = transmission_shares(corr, split, n)
        external = formulas.external_signal(internal_force[sources], divisor, numerator)
        external_force, _ = TransmittedContact(split).external_forces(n, corr, None,
                                                                       internal_force)  # fmt: skip
    signal = np.concatenate((internal, external)).reshape(-1, 3)
    return {
        "lines": np.concatenate((edges, np.stack([sources, targets], axis=1))).astype(np.int64),
        "kind": np.concatenate((np.zeros(len(edges)), np.ones(len(sources)))).astype(np.int64),
        "source": np.concatenate((edges[:, 0], sources)).astype(np.int64),
        "target": np.concatenate((edges[:, 1], targets)).astype(np.int64),
        "signal": signal,
        "signal_magnitude": formulas.vector_norm(signal),
        "weight": np.concatenate((weights, corr.weights)),
        "force": internal_force + external_force + arrays["external_input"],
    }


def node_fields(arrays, report) -> dict[str, np.ndarray]:
    """The point data of :data:`POINT_FIELDS` for every node of the saved final state."""

    state = node_state(arrays)
    return {
        "displacement": arrays["positions"] - arrays["rest_positions"],
        "chi1": arrays["positions"],
        "status": arrays["status"],
        "chi3": arrays["chi3"],
        "chi2_count": state["chi2_count"],
        "contact_force": state["contact_force"],
        "force": edge_signals(arrays, report)["force"],
        "depth": state["depth"],
        "object": arrays["object_index"],
        "node_id": np.arange(len(arrays["positions"])),
    }


def _trace_fields(trace, k: int, rest) -> dict[str, np.ndarray]:
    """The point data of record ``k`` of a trace of all nodes."""
    chi1 = trace.chi1[k]
    n = len(chi1)
    return {
        "displacement": chi1 - rest, "chi1": chi1, "status": trace.status,
        "chi3": np.full(n, trace.chi3[k]), "chi2_count": trace.chi2_count[k],
        "contact_force": trace.contact_force[k], "force": trace.force[k],
        "depth": trace.depth[k], "object": trace.objects, "node_id": trace.nodes,
    }  # fmt: skip


def _object_grid(arrays, fields, obj: int, positions):
    """An object's nodes (points), surface triangles and interior points (vertex cells) as a
    ``meshio.Mesh`` with ``fields`` of its nodes as point data."""
    import meshio

    ids = np.flatnonzero(arrays["object_index"] == obj)
    local = np.full(len(arrays["object_index"]), -1, dtype=np.int64)
    local[ids] = np.arange(len(ids))
    faces = arrays["faces"].reshape(-1, 3)[arrays["face_object"] == obj]
    cells = [("triangle", local[faces])] if len(faces) else []
    loose = np.setdiff1d(np.arange(len(ids)), local[faces].ravel())
    if len(loose):
        cells.append(("vertex", loose[:, None]))
    point_data = {name: np.ascontiguousarray(np.asarray(values)[ids])
                  for name, values in fields.items()}  # fmt: skip
    return meshio.Mesh(np.ascontiguousarray(positions[ids], dtype=np.float64), cells,
                       point_data=point_data)  # fmt: skip


def _file_stem(name: str) -> str:

    return mesh_file_name(name)[: -len(".ply")]


def _write_mesh(path: Path, mesh) -> None:
    import meshio

    meshio.write(path, mesh, file_format="vtu")


def _pvd(entries: list[tuple[int, int, str]]) -> str:
    """A ParaView collection file: ``(round, part, relative file)`` per data set."""
    rows = "".join(f'    <DataSet timestep="{t}" part="{p}" file="{f}"/>\n' for t, p, f in entries)
    return ('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1" '
            f'byte_order="LittleEndian">\n  <Collection>\n{rows}  </Collection>\n'
            "</VTKFile>\n")  # fmt: skip


def series_trace(directory, n_nodes: int | None = None):
    """``(trace, None)`` when the results directory's trace can make a time series of all
    ``n_nodes`` nodes (default: ``report.json``'s count), else ``(None, why)``."""
    import json

    file = Path(directory) / TRACE_FILE
    if n_nodes is None:
        n_nodes = int(json.loads((Path(directory) / REPORT).read_text(encoding="utf-8"))["nodes"])
    if not file.is_file():
        return None, (
            f"{str(directory)!r} has no {TRACE_FILE}: the final state only, no "
            f"{SERIES_FILE} time series (dynnet run records one unless --trace none)"
        )
    trace = Trace.load(file)
    nodes = trace.nodes
    if len(nodes) != n_nodes or not np.array_equal(nodes, np.arange(n_nodes)):
        return None, (f"{file}: holds {len(nodes)} of the {n_nodes} nodes: the final state only, "
                      f"no {SERIES_FILE} time series (it needs a trace of all nodes: dynnet run "
                      "without --trace IDS)")  # fmt: skip
    return trace, None


def _check_out(out: Path) -> None:
    """Refuse to replace anything but an earlier output of :func:`write_vtu`."""
    if not out.exists():
        return
    if not out.is_dir():
        raise InputError(f"--out {str(out)!r}: exists and is not a directory")
    allowed = {".vtu", ".pvd"}
    foreign = [p.name for p in out.iterdir()
               if not (p.suffix in allowed or (p.name == "rounds" and p.is_dir()))]  # fmt: skip
    if foreign:
        raise InputError(f"--out {str(out)!r}: holds other files ({', '.join(sorted(foreign)[:3])})"
                         "; give an empty or new directory")  # fmt: skip


def write_vtu(directory, out=None, *, series: bool = True, progress=None) -> list[Path]:
    """Write one ``.vtu`` per object of a results directory (final state) and, with a trace of
    all nodes and ``series``, the traced rounds (``rounds/<name>-<round>.vtu``) and
    ``rounds.pvd``. ``out`` defaults to ``DIR/vtk``; it is written whole into a temporary
    sibling and renamed into place, so it is never left half-written.

    ``progress``, if given, is called as ``progress(done, total)`` after each file. Returns
    the files written, the object files first (the ``.pvd`` last)."""

    results = read_run_files(directory)
    arrays, report = results.arrays, results.report
    out = Path(directory) / VTU_DIR if out is None else Path(out)
    _check_out(out)
    names = [str(x) for x in arrays["object_names"]]
    trace = series_trace(directory, len(arrays["positions"]))[0] if series else None
    total = len(names) * (1 + (len(trace.rounds) if trace is not None else 0))
    out.absolute().parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-", dir=out.absolute().parent))
    written, done = [], 0
    try:
        fields = node_fields(arrays, report)
        for obj, name in enumerate(names):
            path = f"{_file_stem(name)}.vtu"
            _write_mesh(tmp / path, _object_grid(arrays, fields, obj, arrays["positions"]))
            written.append(path)
            done += 1
            if progress is not None:
                progress(done, total)
        if trace is not None:
            (tmp / "rounds").mkdir()
            entries = []
            for k, t in enumerate(trace.rounds.tolist()):
                traced = _trace_fields(trace, k, arrays["rest_positions"])
                for obj, name in enumerate(names):
                    path = f"rounds/{_file_stem(name)}-{t:05d}.vtu"
                    grid = _object_grid(arrays, traced, obj, traced["chi1"])
                    _write_mesh(tmp / path, grid)
                    entries.append((t, obj, path))
                    written.append(path)
                    done += 1
                    if progress is not None:
                        progress(done, total)
            (tmp / SERIES_FILE).write_text(_pvd(entries), encoding="utf-8")
            written.append(SERIES_FILE)
        if out.exists():
            old = out.with_name(f".{out.name}.old-{os.getpid()}")
            os.replace(out, old)
            os.replace(tmp, out)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return [out / path for path in written]


def write_graph(directory, out=None) -> Path:
    """Write the network of a results directory's final state as lines with the edges' signals
    (:data:`CELL_FIELDS`) and the nodes' state (:data:`POINT_FIELDS`), ``out`` defaulting to
    ``DIR/network-graph.vtu``, atomically. Returns the path."""
    import meshio

    results = read_run_files(directory)
    arrays, report = results.arrays, results.report
    signals = edge_signals(arrays, report)
    fields = node_fields(arrays, report)
    cell_data = {name: [np.ascontiguousarray(signals[name])] for name in CELL_FIELDS}
    mesh = meshio.Mesh(arrays["positions"], [("line", signals["lines"])],
                       point_data=fields, cell_data=cell_data)  # fmt: skip
    out = Path(directory) / GRAPH_FILE if out is None else Path(out)
    if out.suffix != ".vtu":
        raise InputError(f"--out {str(out)!r}: the network graph is a .vtu file")
    return write_atomically(out, lambda p: meshio.write(p, mesh, file_format="vtu"))
