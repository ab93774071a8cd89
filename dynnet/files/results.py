"""A run's results on disk: ``report.json``, ``state.npz``, one mesh per object, figures.

The format is documented (and kept stable) in ``docs/results-format.md``. :func:`write_results`
writes a directory atomically, its figures drawn by :func:`dynnet.drawing.write_figures`;
:func:`read_results` loads one back as :class:`Results`, which shows itself inline in a notebook
(:meth:`Results.view`).

The files without the figures are :mod:`dynnet.files.run_files`'s, below the drawing, the viewer
and the notebook (they read it); this module sits above them and adds what needs them. Every name
of the format (``REPORT``, ``state_arrays``, ``check_out_dir`` ...) is importable from here too.
"""

from __future__ import annotations

import math
import os
from dataclasses import fields
from pathlib import Path

from dynnet import drawing, notebook
from dynnet.files.run_files import _REQUIRED_ARRAYS as _REQUIRED_ARRAYS
from dynnet.files.run_files import (
    FORMAT_NAME,
    FORMAT_VERSION,
    RunFiles,
    check_out_dir,
    mesh_file_name,
    network_arrays,
    state_arrays,
)
from dynnet.files.run_files import REPORT as REPORT
from dynnet.files.run_files import STATE as STATE
from dynnet.files.run_files import TRACE_FILE as TRACE_FILE
from dynnet.files.run_files import _certificate as _certificate
from dynnet.files.run_files import _crossings as _crossings
from dynnet.files.run_files import _object_meshes as _object_meshes
from dynnet.files.run_files import _report as _report
from dynnet.files.run_files import read_run_files as _read_run_files
from dynnet.files.run_files import run_files_from_run as _run_files_from_run
from dynnet.files.run_files import write_run_files as _write_run_files

__all__ = [
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "Results",
    "check_out_dir",
    "mesh_file_name",
    "network_arrays",
    "read_results",
    "results_from_run",
    "state_arrays",
    "write_results",
]


class Results(RunFiles):
    """A results directory loaded back (or a run held in memory in the same shape): the
    :class:`~dynnet.files.run_files.RunFiles` of the run, and its inline view.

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

    def view(self, *, height: int | None = None):
        """The interactive viewer of this run inline in a notebook cell (an iframe holding the
        page of ``dynnet view``): :func:`dynnet.notebook.show`."""
        return notebook.show(self, height=notebook.IFRAME_HEIGHT if height is None else height)


def _as_results(files: RunFiles) -> Results:
    return Results(**{f.name: getattr(files, f.name) for f in fields(RunFiles)})


def write_results(
    result,
    scenario,
    out_dir: str | os.PathLike,
    wall_time_s: float,
    *,
    setup_time_s: float | None = None,
    figures=True,
) -> Path:
    """Write ``result`` (a :class:`dynnet.RunResult`) into ``out_dir``, atomically.

    Everything is written into a temporary sibling directory, which is renamed to ``out_dir``
    only when complete. An existing ``out_dir`` is replaced only then, and only when it is empty
    or holds a ``report.json`` (a previous results directory); anything else is refused, so a
    mistyped ``--out`` cannot delete unrelated files. On any failure nothing is left behind and
    an existing ``out_dir`` is untouched (:func:`dynnet.files.run_files.write_run_files`).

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
    figures : bool or ParallelFigures
        Write the PNG figures (:func:`dynnet.drawing.write_figures`), here or, given a
        :class:`dynnet.drawing.parallel.ParallelFigures`, in its processes while the other files
        are written.

    Returns
    -------
    Path
        ``out_dir``.
    """
    drawer = drawing.write_figures if figures is True else figures
    return _write_run_files(result, scenario, out_dir, wall_time_s, setup_time_s=setup_time_s,
                            figures=drawer)  # fmt: skip


def results_from_run(result, scenario=None, wall_time_s: float = math.nan) -> Results:
    """A :class:`Results` of a :class:`dynnet.RunResult` without writing anything."""
    return _as_results(_run_files_from_run(result, scenario, wall_time_s))


def read_results(directory: str | os.PathLike) -> Results:
    """Load a directory written by :func:`write_results` (``np.load`` with pickles refused)."""
    return _as_results(_read_run_files(directory))
