"""The rounds of a run from its trace (:class:`dynnet.files.trace.Trace`, ``trace.npz``): the
section through the contact animated round by round (GIF, or MP4 with ffmpeg)."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dynnet.drawing._canvas import as_results, new_figure
from dynnet.drawing.meshes import contact_y, draw_section, section_segments
from dynnet.errors import InputError
from dynnet.files.atomic import write_atomically
from dynnet.files.trace import TRACE_FILE, Trace

__all__ = ["Animation", "animate_rounds", "full_positions", "load_trace"]


def load_trace(source):
    """A :class:`dynnet.files.trace.Trace`: ``source`` itself, or read from a ``trace.npz`` file or
    a results directory holding one (InputError when there is none)."""
    if isinstance(source, Trace):
        return source
    if isinstance(source, (str, os.PathLike)):
        path = Path(source)
        return Trace.load(path / TRACE_FILE if path.is_dir() else path)
    raise TypeError(f"trace: {type(source).__name__} is neither a Trace nor a path")


def full_positions(trace, n_nodes: int) -> np.ndarray:
    """``(R, N, 3)`` positions of every node at every recorded round; the trace must hold all
    ``n_nodes`` nodes (``Trace(nodes="all")``, the default of ``dynnet run``)."""
    nodes = trace.nodes
    if len(nodes) != n_nodes or not np.array_equal(nodes, np.arange(n_nodes)):
        raise InputError(f"trace: holds {len(nodes)} of the {n_nodes} nodes; the rounds of the "
                         "whole scene need a trace of all nodes (dynnet run without --trace "
                         "IDS)")  # fmt: skip
    return trace.chi1


def _freeze_background(figure, moving) -> None:
    """Draw everything but the ``moving`` artists once into an image behind the figure and hide
    it, so each frame draws one image and the artists that change (a frame then costs a few
    milliseconds instead of the whole layout of axes, ticks and legends)."""
    for artist in moving:
        artist.set_visible(False)
    figure.canvas.draw()
    background = np.asarray(figure.canvas.buffer_rgba()).copy()
    for ax in figure.axes:
        for artist in (*ax.collections, *ax.lines, *ax.texts):
            artist.set_visible(False)
        if ax.get_legend() is not None:
            ax.get_legend().set_visible(False)
        ax.set_title("")
        ax.set_axis_off()
    for artist in moving:
        artist.set_visible(True)
    figure.figimage(background, zorder=-1)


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


def _moving_box(rest: np.ndarray, positions: np.ndarray, share: float = 0.25):
    """The x-z box, padded by 15 %, around every node that moves more than ``share`` of the
    largest displacement in some round (the contact region), as ``(xlim, zlim)``; None when
    nothing moves."""
    moved = np.linalg.norm(positions - rest[None], axis=2).max(axis=0)
    if not (moved.max() > 0):
        return None
    chosen = moved > share * moved.max()
    xz = np.concatenate((rest[chosen], positions[:, chosen].reshape(-1, 3)))[:, [0, 2]]
    lo, hi = xz.min(axis=0), xz.max(axis=0)
    pad = 0.15 * float((hi - lo).max())
    return (lo[0] - pad, hi[0] + pad), (lo[1] - pad, hi[1] + pad)


def animate_rounds(data, trace, path, *, fps: float = 8.0, size=(9.0, 4.2), dpi: int = 72,
                   figure=None, zoom: bool = True, progress=None) -> Animation:  # fmt: skip
    """Animate the rounds of a trace: the section through the contact at each recorded round
    (before dashed, that round solid) beside the max penetration depth and max force of the
    traced nodes per round, with the current round marked. One frame per record of the trace.

    Parameters
    ----------
    data : Results, RunResult or results directory
        The run (for its faces and rest positions).
    trace : Trace or path
        A :class:`dynnet.files.trace.Trace`, a ``trace.npz`` or a results directory holding one; it
        must hold all nodes.
    path : path
        ``.gif`` (Pillow) or ``.mp4`` (needs ffmpeg; a clear error otherwise). Written
        atomically (a temporary file renamed).
    figure : matplotlib Figure, optional
        Draw on this figure (cleared) instead of a new one of ``size`` inches at ``dpi``.
    zoom : bool
        Show only the region of the section where nodes move (more than 25 % of the largest
        displacement), not the whole objects.
    progress : callable, optional
        Called as ``progress(frames done, frames)`` after each frame (:mod:`dynnet.progress`).

    Returns
    -------
    Animation
    """
    from matplotlib.ticker import NullLocator

    res = as_results(data)
    arrays = load_trace(trace).arrays()
    positions = full_positions(load_trace(trace), len(res["status"]))
    path = Path(path)
    writer = _writer(path, fps)
    if figure is None:
        figure = new_figure(size, dpi)
    figure.clear()
    left, right = figure.subplots(1, 2, width_ratios=(1.1, 1.0))
    y = contact_y(res)
    section = draw_section(res, left, y=y, positions=positions[0], label="round", legend=False)
    left.set_title("section: before (dashed), the round (solid)")
    box = _moving_box(res.rest_positions, positions) if zoom else None
    if box is not None:
        left.set_xlim(*box[0])
        left.set_ylim(*box[1])
    faces, face_object = res["faces"], res["face_object"]
    rounds = arrays["rounds"]
    mobile = arrays["status"] == 1
    force = np.linalg.norm(arrays["force"][:, mobile], axis=2)
    curves = {"max penetration depth": arrays["depth"].max(axis=1),
              "max force (mobile)": force.max(axis=1) if mobile.any() else 0 * rounds}  # fmt: skip
    for label, values in curves.items():
        right.plot(rounds, np.where(values > 0, values, np.nan), label=label)
    right.set_yscale("log")
    right.yaxis.set_minor_locator(NullLocator())  # every tick is laid out again in every frame
    right.set_xlabel("round")
    right.grid(True, alpha=0.3)
    right.legend(fontsize="small")
    marker = right.axvline(rounds[0], color="black", linewidth=1.0)
    figure.subplots_adjust(left=0.07, right=0.97, wspace=0.25)
    moving = [*section[1::2], marker]
    _freeze_background(figure, moving)
    owned = [faces[face_object == b] for b in range(len(res.names))]

    def write(tmp: Path) -> None:
        with writer.saving(figure, str(tmp), dpi):
            for r, t in enumerate(rounds):
                for b, own in enumerate(owned):
                    section[2 * b + 1].set_segments(
                        section_segments(positions[r], own, y)[:, :, [0, 2]]
                    )
                marker.set_xdata([t, t])
                inside = int((arrays["depth"][r] > 0).sum())
                figure.suptitle(f"round {t}: {inside} penetrating, max depth "
                                f"{arrays['depth'][r].max():.3g}")  # fmt: skip
                writer.grab_frame()
                if progress is not None:
                    progress(r + 1, len(rounds))

    write_atomically(path, write)
    return Animation(path=path, frames=len(rounds), figure=figure, section=section,
                     marker=marker)  # fmt: skip
