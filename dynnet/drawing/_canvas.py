"""What every figure module shares: the figure size, the colours, a figure on the Agg canvas,
the data adapter. matplotlib is imported inside the functions only (``import dynnet.drawing``
stays free of it)."""

from __future__ import annotations

import numpy as np

from dynnet.files.run_files import RunFiles, read_run_files, run_files_from_run

#: every figure of :func:`dynnet.drawing.write_figures` is FIGURE_SIZE inches at DPI dots per
#: inch: 1000 x 750 pixels
FIGURE_SIZE = (10.0, 7.5)
DPI = 100
#: the 3D view: elevation and azimuth in degrees (a side view from slightly below, as in the
#: paper's figures of the sphere under the cube)
VIEW = (12.0, -60.0)
#: one colour per object (cycled)
COLOURS = ("#d95f02", "#1b9e77", "#7570b3", "#e7298a", "#66a61e", "#e6ab02")


def object_colour(b: int) -> str:
    return COLOURS[b % len(COLOURS)]


def as_results(data):
    """``data`` as a :class:`dynnet.files.results.Results`: a Results, a :class:`dynnet.RunResult`,
    or a results directory (path)."""
    import os

    if isinstance(data, RunFiles):
        return data
    if isinstance(data, (str, os.PathLike)):
        return read_run_files(data)
    if hasattr(data, "network") and hasattr(data, "history"):
        return run_files_from_run(data)
    raise TypeError(
        f"data: {type(data).__name__} is neither a Results, a RunResult nor a results directory"
    )


def new_figure(size=FIGURE_SIZE, dpi: int = DPI):
    """A matplotlib Figure on its own Agg canvas (no pyplot, no global backend change)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=size, dpi=dpi)
    FigureCanvasAgg(figure)
    return figure


def new_axes(projection: str | None = None, size=FIGURE_SIZE, dpi: int = DPI):
    """``(figure, ax)``: a new figure with one Axes (``projection="3d"`` for a 3D one)."""
    figure = new_figure(size, dpi)
    ax = figure.add_subplot(projection=projection) if projection else figure.add_subplot()
    return figure, ax


def equal_3d(ax, points: np.ndarray, *, axis: bool = True) -> None:
    """Equal scales on a 3D Axes around ``points``; ``axis=False`` hides panes, ticks and grid
    (a 3D Axes' tick layout is most of the cost of drawing it)."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre, half = (lo + hi) / 2.0, max(float((hi - lo).max()) / 2.0, 1e-12)
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1, 1, 1), zoom=1.0 if axis else 1.35)
    if axis:
        ax.set_xlabel("x")
        ax.set_ylabel("y")
        ax.set_zlabel("z")
    else:
        ax.set_axis_off()


def value_norm(values, vmax: float | None = None):
    """A colour scale from 0 to ``vmax`` (default the largest finite value, 1 if none > 0)."""
    from matplotlib.colors import Normalize

    if vmax is None:
        values = np.asarray(values, dtype=float)
        finite = values[np.isfinite(values)]
        vmax = float(finite.max()) if finite.size else 1.0
    return Normalize(vmin=0.0, vmax=vmax if vmax > 0 else 1.0)
