"""The rounds of a run from its saved trace (docs/results-format.md, ``trace.npz``): reading a
trace and animating the section through the contact round by round (GIF, or MP4 with ffmpeg)."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dynnet.drawing._canvas import as_results, new_figure
from dynnet.errors import InputError

__all__ = ["Animation", "TRACE_FILE", "animate_rounds", "full_positions", "trace_arrays"]

TRACE_FILE = "trace.npz"
#: the arrays of a trace and their shapes (R rounds recorded, T nodes traced)
TRACE_SHAPES = {
    "rounds": ("R",), "nodes": ("T",), "objects": ("T",), "status": ("T",),
    "chi1": ("R", "T", 3), "force": ("R", "T", 3), "depth": ("R", "T"),
    "chi2_count": ("R", "T"), "contact_force": ("R", "T"), "alpha": ("R",), "chi3": ("R",),
}  # fmt: skip


def trace_arrays(source) -> dict[str, np.ndarray]:
    """The arrays of a trace: from a ``trace.npz`` file, a results directory holding one, a
    mapping of arrays, or a :class:`dynnet.trace.Trace` (its ``save`` format is read back).

    Raises :class:`~dynnet.errors.InputError` when the file is missing or an array is missing or
    of the wrong shape.
    """
    if isinstance(source, (str, os.PathLike)):
        path = Path(source)
        if path.is_dir():
            path = path / TRACE_FILE
        if not path.is_file():
            raise InputError(f"{str(path)!r}: no trace (run with --trace to record one)")
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: data[name] for name in data.files}
    elif isinstance(source, Mapping):
        arrays = {name: np.asarray(value) for name, value in source.items()}
    elif hasattr(source, "save"):
        with tempfile.TemporaryDirectory() as tmp:
            source.save(Path(tmp) / TRACE_FILE)
            return trace_arrays(Path(tmp) / TRACE_FILE)
    else:
        raise TypeError(f"trace: {type(source).__name__} is not a path, mapping or Trace")
    sizes: dict[str, int] = {}
    for name, shape in TRACE_SHAPES.items():
        if name not in arrays:
            raise InputError(f"trace: no array {name!r} (arrays: {', '.join(sorted(arrays))})")
        got = arrays[name].shape
        ok = len(got) == len(shape)
        for size, want in zip(got, shape, strict=False):
            ok = ok and (size == want if isinstance(want, int) else
                         sizes.setdefault(want, size) == size)  # fmt: skip
        if not ok:
            raise InputError(f"trace: {name}.shape = {got}, must be {shape} with R = "
                             f"{sizes.get('R', '?')} rounds and T = {sizes.get('T', '?')} "
                             "nodes")  # fmt: skip
    return arrays


def full_positions(trace: dict, n_nodes: int) -> np.ndarray:
    """``(R, N, 3)`` positions of every node at every recorded round; the trace must hold all
    ``n_nodes`` nodes (``Trace(nodes="all")``, the default of ``dynnet run``)."""
    nodes = trace["nodes"]
    if len(nodes) != n_nodes or not np.array_equal(nodes, np.arange(n_nodes)):
        raise InputError(f"trace: holds {len(nodes)} of the {n_nodes} nodes; the rounds of the "
                         "whole scene need a trace of all nodes (dynnet run without --trace "
                         "IDS)")  # fmt: skip
    return trace["chi1"]


@dataclass
class Animation:
    """What :func:`animate_rounds` wrote and drew: the file, the number of frames, the figure
    and its artists (the section's LineCollections, the round marker)."""

    path: Path
    frames: int
    figure: object
    section: list
    marker: object


def _writer(path: Path, fps: float):
    from matplotlib import animation

    suffix = path.suffix.lower()
    if suffix == ".gif":
        return animation.PillowWriter(fps=fps)
    if suffix == ".mp4":
        if not animation.writers.is_available("ffmpeg"):
            raise InputError(f"{str(path)!r}: an MP4 needs ffmpeg on the PATH, which is not "
                             "installed; write a .gif instead (or install ffmpeg)")  # fmt: skip
        return animation.FFMpegWriter(fps=fps)
    raise InputError(f"{str(path)!r}: unknown animation format {suffix!r}; use .gif or .mp4")


def animate_rounds(data, trace, path, *, fps: float = 8.0, size=(10.0, 4.8), dpi: int = 80,
                   figure=None) -> Animation:  # fmt: skip
    """Animate the rounds of a trace: the section through the contact at each recorded round
    (before dashed, that round solid) beside the max penetration depth and max force of the
    traced nodes per round, with the current round marked. One frame per record of the trace.

    Parameters
    ----------
    data : Results, RunResult or results directory
        The run (for its faces and rest positions).
    trace : path, mapping or Trace
        See :func:`trace_arrays`; it must hold all nodes.
    path : path
        ``.gif`` (Pillow) or ``.mp4`` (needs ffmpeg; a clear error otherwise). Written
        atomically (a temporary file renamed).
    figure : matplotlib Figure, optional
        Draw on this figure (cleared) instead of a new one of ``size`` inches at ``dpi``.

    Returns
    -------
    Animation
    """
    from dynnet.drawing.meshes import contact_y, draw_section, section_segments

    res = as_results(data)
    arrays = trace_arrays(trace)
    positions = full_positions(arrays, len(res["status"]))
    path = Path(path)
    writer = _writer(path, fps)
    if figure is None:
        figure = new_figure(size, dpi)
    figure.clear()
    left, right = figure.subplots(1, 2, width_ratios=(1.1, 1.0))
    y = contact_y(res)
    section = draw_section(res, left, y=y, positions=positions[0], label="round", legend=False)
    faces, face_object = res["faces"], res["face_object"]
    rounds = arrays["rounds"]
    mobile = arrays["status"] == 1
    force = np.linalg.norm(arrays["force"][:, mobile], axis=2)
    curves = {"max penetration depth": arrays["depth"].max(axis=1),
              "max force (mobile)": force.max(axis=1) if mobile.any() else 0 * rounds}  # fmt: skip
    for label, values in curves.items():
        right.plot(rounds, np.where(values > 0, values, np.nan), label=label)
    right.set_yscale("log")
    right.set_xlabel("round")
    right.grid(True, alpha=0.3)
    right.legend(fontsize="small")
    marker = right.axvline(rounds[0], color="black", linewidth=1.0)
    figure.subplots_adjust(left=0.07, right=0.97, wspace=0.25)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=path.parent)
    os.close(handle)
    try:
        with writer.saving(figure, tmp, dpi):
            for r, t in enumerate(rounds):
                for b in range(len(res.names)):
                    own = faces[face_object == b]
                    section[2 * b + 1].set_segments(
                        section_segments(positions[r], own, y)[:, :, [0, 2]])
                marker.set_xdata([t, t])
                inside = int((arrays["depth"][r] > 0).sum())
                left.set_title(f"round {t}: {inside} penetrating, max depth "
                               f"{arrays['depth'][r].max():.3g}")  # fmt: skip
                writer.grab_frame()
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return Animation(path=path, frames=len(rounds), figure=figure, section=section,
                     marker=marker)  # fmt: skip
