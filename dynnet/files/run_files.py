"""A run's files on disk without its figures: ``report.json``, ``state.npz``, one mesh per object.

The format is documented (and kept stable) in ``docs/results-format.md``. :func:`write_run_files`
writes a directory atomically (its figures drawn by what the caller passes);
:func:`read_run_files` loads one back as :class:`RunFiles`. This module sits below the drawing,
the viewer and the notebook, which read it; :mod:`dynnet.files.results` above them adds the
figures (:func:`~dynnet.files.results.write_results`) and the inline view
(:meth:`~dynnet.files.results.Results.view`).
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import dynnet
from dynnet.certificate import certify
from dynnet.errors import InputError, InputTypeError
from dynnet.files.checkpoint import CHECKPOINT
from dynnet.files.trace import TRACE_FILE, Trace
from dynnet.inspection import Inspectable, Table, fields, history_table
from dynnet.inspection import jsonable as _jsonable

__all__ = [
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "RunFiles",
    "check_out_dir",
    "mesh_file_name",
    "network_arrays",
    "read_run_files",
    "run_files_from_run",
    "state_arrays",
    "write_run_files",
]

#: the arrays every state.npz has (read_run_files refuses one without them)
_REQUIRED_ARRAYS = ("rest_positions", "positions", "status", "object_index", "object_names")
FORMAT_NAME = "dynnet-results"
#: bumped only on incompatible changes (new keys may be added without a bump)
FORMAT_VERSION = 1
REPORT = "report.json"
STATE = "state.npz"


def mesh_file_name(name: str) -> str:
    """``<name>.ply``, with characters other than letters, digits, ``_ . -`` replaced by ``_``."""
    return re.sub(r"[^A-Za-z0-9_.-]", "_", name) + ".ply"


def _finite_or_none(value: float) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


def state_arrays(result) -> dict[str, np.ndarray]:
    """The arrays of ``state.npz`` for a :class:`dynnet.RunResult` (no object arrays)."""
    arrays = network_arrays(result.network)
    if "contact_vertices" in arrays:
        # the gap the contacts are held at (options margin, in mean edge lengths)
        margin = float(result.settings.get("options", {}).get("margin", 0.0))
        arrays["contact_margin"] = np.array(margin * result.network.mean_edge_length())
    if getattr(result, "depth", None) is not None:  # the run's own measure, section 2.12
        arrays["depth"] = np.asarray(result.depth, dtype=np.float64)
    # contacts beyond one per vertex (dynnet.contact.creases): the certificate needs their forces
    arrays.update(getattr(result, "extra_contacts", {}))
    arrays["history_round"] = np.array([r.round for r in result.history], dtype=np.int64)
    for name, values in result.history_arrays().items():
        arrays[f"history_{name}"] = np.asarray(values)
    for name, value in arrays.items():
        if value.dtype == object:
            raise TypeError(f"state array {name!r} has dtype object; state.npz holds no pickles")
    return arrays


def network_arrays(net) -> dict[str, np.ndarray]:
    """The arrays of ``state.npz`` that describe a network's current state (no history)."""
    n = net.n_nodes
    corr = net.correspondences()
    faces = net.faces if net.faces is not None else np.zeros((0, 3), dtype=np.int64)
    face_object = net.face_object if net.face_object is not None else np.zeros(0, dtype=np.int64)
    arrays = {
        "rest_positions": np.asarray(net.rest_positions, dtype=np.float64),
        "positions": np.asarray(net.positions(), dtype=np.float64).reshape(n, 3),
        "status": np.asarray(net.status, dtype=np.int64),
        "object_index": np.asarray(net.object_index, dtype=np.int64),
        "object_names": np.asarray(net.names, dtype=str),
        "surface": np.asarray(net.topology.surface, dtype=bool),
        "k": np.asarray(net.k, dtype=np.float64),
        "h": np.asarray(net.h, dtype=np.float64),
        "internal_edges": np.asarray(net.internal_edges, dtype=np.int64).reshape(-1, 2),
        "internal_weights": np.asarray(net.internal_weights(), dtype=np.float64).reshape(-1),
        "correspondences": np.asarray(corr.pairs(), dtype=np.int64).reshape(-1, 2),
        "correspondence_weights": np.asarray(corr.weights, dtype=np.float64).reshape(-1),
        "chi3": net._counters(),
        "external_input": np.asarray(net.external_input, dtype=np.float64),
        "faces": np.asarray(faces, dtype=np.int64).reshape(-1, 3),
        "face_object": np.asarray(face_object, dtype=np.int64),
    }
    if corr.on_surface:
        arrays["correspondence_faces"] = np.asarray(corr.faces, dtype=np.int64)
        arrays["correspondence_normals"] = np.asarray(corr.normals, dtype=np.float64)
        arrays["correspondence_gaps"] = np.asarray(corr.gaps, dtype=np.float64)
        # the converging mode's contact forces, one per contact vertex (lambda >= 0)
        contacts = net._chi2()[1]
        forces = [contacts.get(v) for v in corr.vertices.tolist()]
        arrays["contact_vertices"] = np.asarray(corr.vertices, dtype=np.int64)
        arrays["contact_forces"] = np.array(
            [0.0 if c is None else c.force for c in forces], dtype=np.float64
        )
        arrays["contact_normals"] = np.asarray(corr.normals, dtype=np.float64).reshape(-1, 3)
    return arrays


def _object_meshes(arrays: dict[str, np.ndarray], names) -> dict[str, tuple]:
    """``{name: (node ids, local faces)}`` of every object's surface."""
    out = {}
    faces, face_object = arrays["faces"], arrays["face_object"]
    for b, name in enumerate(names):
        own = faces[face_object == b]
        ids = np.unique(own)
        local = np.searchsorted(ids, own) if len(own) else own.reshape(0, 3)
        out[name] = (ids, local)
    return out


def _crossings(result) -> dict:
    """What the certificate found of the surfaces crossing (:mod:`dynnet.certificate`): edges of
    one object's surface through another's faces, and the intersection volume of the deformed
    solids (None where it has no meaning: manifold3d missing, or torn meshes)."""
    item = result.certificate["edge_crossings"]
    return {
        "edge_triangle_crossings": item.value if item.evaluated else None,
        "intersection_volume": _jsonable(item.details.get("intersection_volume")),
    }


def _certificate(result, arrays):
    """The run's certificate, or one made now for a result that has none."""
    if getattr(result, "certificate", None) is None:
        result.certificate = certify(arrays, result.eps1, result.eps2)
    return result.certificate


def _report(result, scenario, arrays, wall_time_s: float, setup_time_s: float | None) -> dict:
    """``report.json``'s content."""
    net = result.network
    certificate = _certificate(result, arrays)
    settings = dict(result.settings)
    counts = np.bincount(arrays["object_index"], minlength=net.n_objects)
    objects = []
    for b, name in enumerate(net.names):
        on_faces = arrays["face_object"] == b
        objects.append(
            {
                "name": name,
                "nodes": int(counts[b]),
                "surface_vertices": int((arrays["surface"] & (arrays["object_index"] == b)).sum()),
                "faces": int(on_faces.sum()),
                "fixed_nodes": int(((arrays["status"] == 0) & (arrays["object_index"] == b)).sum()),
                "k": float(net.k[b]),
                "h": float(net.h[b]),
                "mesh": mesh_file_name(name),
            }
        )
    return {
        "format": FORMAT_NAME,
        "format_version": FORMAT_VERSION,
        "dynnet_version": dynnet.__version__,
        "converged": bool(result.converged),
        "status": result.status,
        "rounds": int(result.rounds),
        "max_penetration": _finite_or_none(result.max_penetration),
        "max_residual_force": _finite_or_none(result.max_residual_force),
        "eps1": _finite_or_none(result.eps1),
        "eps2": _finite_or_none(result.eps2),
        "engine": result.engine,
        "mode": settings.get("mode", "paper"),
        "options": _jsonable(settings.get("options", {})),
        "settings": _jsonable(settings),
        "wall_time_s": _finite_or_none(float(wall_time_s)),
        "setup_time_s": None if setup_time_s is None else float(setup_time_s),
        "nodes": int(net.n_nodes),
        "internal_edges": int(len(net.internal_edges)),
        "external_edges_conceptual": int(net.external_edges_conceptual),
        "active_external_edges": int(net.active_external_edges),
        "objects": objects,
        "certificate": certificate.as_dict(),
        "certificate_time_s": float(certificate.seconds),
        "warnings": list(getattr(result, "warnings", [])),
        "surface_crossings": _crossings(result),
        "mesh_repairs": _jsonable(getattr(scenario, "mesh_repairs", dict)()),
        "scenario": {
            "name": None if scenario is None else scenario.name,
            "path": None
            if getattr(scenario, "path", None) is None
            else str(Path(scenario.path).absolute()),
            "text": None if scenario is None else scenario.source,
            "parsed": None if scenario is None else _jsonable(scenario.as_dict()),
        },
    }


def _is_replaceable(directory: Path) -> bool:
    """An existing directory may be replaced when it is empty or holds a previous report or a
    checkpoint (:mod:`dynnet.files.checkpoint`)."""
    return directory.is_dir() and (
        not any(directory.iterdir())
        or (directory / REPORT).is_file()
        or (directory / CHECKPOINT).is_file()
    )


def check_out_dir(out_dir: str | os.PathLike) -> None:
    """Raise :class:`~dynnet.errors.InputError` unless :func:`write_run_files` may write
    ``out_dir``: new, or an empty directory, or one holding results or a checkpoint."""
    out = Path(out_dir)
    if out.exists() and not _is_replaceable(out):
        kind = "a directory that is not a dynnet results directory" if out.is_dir() else "a file"
        raise InputError(
            f"out_dir = {str(out)!r}: exists and is {kind} (no {REPORT}); refusing to replace "
            "it: choose a new or empty directory"
        )


def write_run_files(
    result,
    scenario,
    out_dir: str | os.PathLike,
    wall_time_s: float,
    *,
    setup_time_s: float | None = None,
    figures=None,
) -> Path:
    """Write ``result`` (a :class:`dynnet.RunResult`) into ``out_dir``, atomically.

    Everything is written into a temporary sibling directory, which is renamed to ``out_dir``
    only when complete. An existing ``out_dir`` is replaced only then, and only when it is empty
    or holds a ``report.json`` (a previous results directory); anything else is refused, so a
    mistyped ``--out`` cannot delete unrelated files. On any failure nothing is left behind and
    an existing ``out_dir`` is untouched.

    Parameters
    ----------
    result : RunResult
    scenario : Scenario or None
        Recorded in ``report.json`` (its text and parsed dict).
    out_dir : path
    wall_time_s : float
        Time of the run, recorded in the report.
    setup_time_s : float, optional
        Time to build the network and detector, recorded in the report.
    figures : None, callable or ParallelFigures
        What draws the figures: nothing (None or False), ``figures(run_files, directory)`` here
        (:func:`dynnet.files.results.write_results` passes :func:`dynnet.drawing.write_figures`),
        or a :class:`dynnet.drawing.parallel.ParallelFigures` (``start``, ``wait``, ``close``),
        in its processes while the other files are written.

    Returns
    -------
    Path
        ``out_dir``.
    """
    out = Path(out_dir)
    check_out_dir(out)
    parent = out.absolute().parent
    parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-", dir=parent))
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o777 & ~umask)  # mkdtemp makes it private; results are ordinary files
        arrays = state_arrays(result)
        parallel = hasattr(figures, "start")
        report = _report(result, scenario, arrays, wall_time_s, setup_time_s)
        if parallel:  # drawn in other processes while this one writes the files
            figures.start(report, arrays, tmp)
        np.savez_compressed(tmp / STATE, **arrays)
        if getattr(result, "trace", None) is not None:
            np.savez(tmp / TRACE_FILE, **result.trace.arrays())
        (tmp / REPORT).write_text(
            json.dumps(report, indent=2, allow_nan=False) + "\n", encoding="utf-8"
        )
        _write_meshes(arrays, result.network.names, tmp)
        if parallel:
            figures.wait()
        elif figures:
            figures(_in_memory(report, arrays, tmp), tmp)
        _swap_into_place(tmp, out)
    except BaseException:
        if parallel:  # stop drawing into the directory before removing it
            figures.close()
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out


def _write_meshes(arrays: dict[str, np.ndarray], names, directory: Path) -> None:
    import trimesh

    for name, (ids, local) in _object_meshes(arrays, names).items():
        if len(local) == 0:
            continue
        mesh = trimesh.Trimesh(arrays["positions"][ids], local, process=False)
        mesh.export(directory / mesh_file_name(name))


def _swap_into_place(tmp: Path, out: Path) -> None:
    if not out.exists():
        os.replace(tmp, out)
        return
    old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=tmp.parent))
    os.rmdir(old)
    os.replace(out, old)
    try:
        os.replace(tmp, out)
    except BaseException:
        os.replace(old, out)
        raise
    shutil.rmtree(old, ignore_errors=True)


@dataclass
class RunFiles(Inspectable):
    """A results directory loaded back (or a run held in memory in the same shape); the
    :class:`dynnet.files.results.Results` users get adds the inline view.

    Attributes
    ----------
    report : dict
        ``report.json``.
    arrays : dict of str -> ndarray
        ``state.npz``.
    meshes : dict of str -> trimesh.Trimesh
        The deformed surface of each object, by name (``<name>.ply``).
    directory : Path or None
    """

    report: dict
    arrays: dict[str, np.ndarray]
    meshes: dict = field(default_factory=dict)
    directory: Path | None = None

    def __getitem__(self, key: str) -> np.ndarray:
        return self.arrays[key]

    @property
    def trace(self):
        """The run's :class:`dynnet.files.trace.Trace` (``trace.npz``); InputError when not
        saved."""
        if self.directory is None:
            raise InputError("results held in memory have no trace file")
        trace = Trace.load(self.directory / TRACE_FILE)
        trace.describe(self.names, self.arrays["rest_positions"])
        return trace

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(str(x) for x in self.arrays["object_names"])

    @property
    def positions(self) -> np.ndarray:
        return self.arrays["positions"]

    @property
    def rest_positions(self) -> np.ndarray:
        return self.arrays["rest_positions"]

    @property
    def displacement(self) -> np.ndarray:
        """``|chi1 - P|`` of every node, ``(N,)``."""
        return np.linalg.norm(self.positions - self.rest_positions, axis=1)

    @property
    def history(self) -> dict[str, np.ndarray]:
        """The ``history_*`` arrays without the prefix."""
        return {k[len("history_") :]: v for k, v in self.arrays.items() if k.startswith("history_")}

    def _tables(self):
        r = self.report
        summary = fields(
            "Results",
            [
                (key, r.get(key))
                for key in (
                    "status",
                    "rounds",
                    "engine",
                    "mode",
                    "nodes",
                    "max_penetration",
                    "max_residual_force",
                    "wall_time_s",
                )
            ]
            + [("directory", str(self.directory))],
        )
        objects = Table("objects", ("name", "nodes", "surface", "fixed", "faces", "k", "h"), [
            [o.get(k) for k in ("name", "nodes", "surface_vertices", "fixed_nodes", "faces", "k",
                                "h")] for o in r.get("objects", [])])  # fmt: skip
        tables = [summary, objects]
        if "history_round" in self.arrays:
            tables.append(history_table(self.history))
        return tables

    def __repr__(self) -> str:
        r = self.report
        return (
            f"{type(self).__name__}(status={r.get('status')!r}, rounds={r.get('rounds')}, "
            f"nodes={r.get('nodes')}, directory={str(self.directory)!r})"
        )


def _in_memory(report: dict, arrays: dict[str, np.ndarray], directory: Path | None) -> RunFiles:
    return RunFiles(report=report, arrays=arrays, meshes={}, directory=directory)


def run_files_from_run(result, scenario=None, wall_time_s: float = math.nan) -> RunFiles:
    """The :class:`RunFiles` of a :class:`dynnet.RunResult` without writing anything."""
    arrays = state_arrays(result)
    return _in_memory(_report(result, scenario, arrays, wall_time_s, None), arrays, None)


def read_run_files(directory: str | os.PathLike) -> RunFiles:
    """Load a directory written by :func:`write_run_files` (``np.load`` with pickles refused)."""
    import trimesh

    if not isinstance(directory, (str, os.PathLike)):
        raise InputTypeError(f"directory = {directory!r}: must be a path (str or os.PathLike)")
    directory = Path(directory)
    report_file, state_file = directory / REPORT, directory / STATE
    for file in (report_file, state_file):
        if not file.is_file():
            raise InputError(f"{str(directory)!r}: no {file.name}; not a dynnet results directory")
    try:
        report = json.loads(report_file.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise InputError(f"{report_file}: not valid JSON: {error}") from None
    if not isinstance(report, dict):
        raise InputError(f"{report_file}: holds a {type(report).__name__}, not a report object")
    try:
        with np.load(state_file, allow_pickle=False) as data:
            arrays = {name: data[name] for name in data.files}
    except (ValueError, OSError, EOFError, zipfile.BadZipFile) as error:
        # allow_pickle=False refuses object arrays and pickles with a ValueError
        raise InputError(f"{state_file}: not a dynnet state.npz (numpy arrays without "
                         f"pickles): {error}") from None  # fmt: skip
    missing = [name for name in _REQUIRED_ARRAYS if name not in arrays]
    if missing:
        raise InputError(f"{state_file}: lacks the arrays {', '.join(missing)}; not written by "
                         "dynnet.files.results.write_results")  # fmt: skip
    meshes = {}
    for name in arrays["object_names"]:
        file = directory / mesh_file_name(str(name))
        if file.is_file():
            try:
                meshes[str(name)] = trimesh.load(file, force="mesh", process=False)
            except Exception as error:  # noqa: BLE001 - trimesh raises many kinds on bad files
                raise InputError(f"{file}: cannot be read as a mesh: {error}") from None
    return RunFiles(report=report, arrays=arrays, meshes=meshes, directory=directory)
