"""Figures of a run: the scene before and after, a section through the contact, displacement
colour, convergence curves (the views of the paper's Figures 5-7).

matplotlib is imported lazily, inside the functions, and only through its object API on the Agg
canvas (no pyplot, no global backend change, nothing shown). Every ``draw_*`` function takes an
optional ``ax`` (a new figure is made without one) and returns what it drew. The data argument
``data`` is a :class:`dynnet.results.Results` (from :func:`dynnet.results.read_results`) or a
:class:`dynnet.RunResult`.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

__all__ = [
    "DPI",
    "FIGURE_FILES",
    "FIGURE_SIZE",
    "draw_convergence",
    "draw_displacement",
    "draw_scene",
    "draw_section",
    "contact_view",
    "section_segments",
    "write_figures",
]

#: every figure is FIGURE_SIZE inches at DPI dots per inch: 1000 x 750 pixels
FIGURE_SIZE = (10.0, 7.5)
DPI = 100
FIGURE_FILES = ("scene_before.png", "scene_after.png", "section.png", "displacement.png",
                "convergence.png")  # fmt: skip
#: the 3D view: elevation and azimuth in degrees (a side view from slightly below, as in the
#: paper's figures of the sphere under the cube)
VIEW = (12.0, -60.0)
_COLOURS = ("#d95f02", "#1b9e77", "#7570b3", "#e7298a", "#66a61e", "#e6ab02")


def _as_results(data):
    from dynnet.results import Results, results_from_run

    if isinstance(data, Results):
        return data
    if hasattr(data, "network") and hasattr(data, "history"):
        return results_from_run(data)
    raise TypeError(f"data: {type(data).__name__} is neither a Results nor a RunResult")


def _new_axes(projection: str | None = None):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=FIGURE_SIZE, dpi=DPI)
    FigureCanvasAgg(figure)
    ax = figure.add_subplot(projection=projection) if projection else figure.add_subplot()
    return figure, ax


def _equal_3d(ax, points: np.ndarray) -> None:
    lo, hi = points.min(axis=0), points.max(axis=0)
    centre, half = (lo + hi) / 2.0, max(float((hi - lo).max()) / 2.0, 1e-12)
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("z")


def draw_scene(
    data, which: str = "after", ax=None, *, values=None, cmap="viridis", alpha=0.9,
    objects=None, view=None,
):  # fmt: skip
    """The objects' surfaces in 3D, before (rest positions ``P``) or after (final ``chi1``).

    Parameters
    ----------
    data : Results or RunResult
    which : {"before", "after"}
    ax : mpl_toolkits.mplot3d.Axes3D, optional
    values : (N,) float, optional
        Colour the faces by the mean of their vertices' values (e.g. displacement) instead of
        one colour per object; the colour scale runs from 0 to the largest value of all nodes.
    objects : sequence of int, optional
        Draw only these objects (default all).
    view : (elevation, azimuth), optional
        In degrees; default :data:`VIEW`.

    Returns
    -------
    list of Poly3DCollection
        One per object.
    """
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    if which not in ("before", "after"):
        raise ValueError(f"which = {which!r}: must be 'before' or 'after'")
    res = _as_results(data)
    if ax is None:
        _, ax = _new_axes("3d")
    points = res.rest_positions if which == "before" else res.positions
    faces, face_object = res["faces"], res["face_object"]
    colour_map = norm = None
    if values is not None:
        from matplotlib import colormaps

        colour_map = colormaps[cmap] if isinstance(cmap, str) else cmap
        norm = _value_norm(values)
        values = np.asarray(values, dtype=float)
    drawn = []
    chosen = range(len(res.names)) if objects is None else [int(b) for b in objects]
    for b in chosen:
        name = res.names[b]
        own = faces[face_object == b]
        if not len(own):
            continue
        collection = Poly3DCollection(points[own], linewidths=0.1, alpha=alpha)
        if values is None:
            collection.set_facecolor(_COLOURS[b % len(_COLOURS)])
            collection.set_edgecolor("#333333")
        else:
            colours = colour_map(norm(values[own].mean(axis=1)))
            collection.set_facecolor(colours)
            collection.set_edgecolor(colours)
        collection.set_label(name)
        ax.add_collection3d(collection)
        drawn.append(collection)
    on = np.isin(face_object, list(chosen))
    shown = points[np.unique(faces[on])] if on.any() else points
    _equal_3d(ax, shown)
    ax.view_init(*(VIEW if view is None else view))
    ax.set_title(f"{which}: " + ", ".join(res.names[b] for b in chosen))
    return drawn


def contact_view(data, obj: int) -> tuple[float, float]:
    """A view (elevation, azimuth) of object ``obj`` from the side of the other objects, so its
    contact region faces the camera (elevation clamped to +-60 degrees)."""
    res = _as_results(data)
    points, owner = res.rest_positions, res["object_index"]
    direction = points[owner != obj].mean(axis=0) - points[owner == obj].mean(axis=0)
    length = float(np.linalg.norm(direction))
    if length == 0:
        return VIEW
    elevation = float(np.degrees(np.arcsin(np.clip(direction[2] / length, -1, 1))))
    elevation = float(np.clip(elevation, -60.0, 60.0))
    if abs(direction[0]) + abs(direction[1]) < 1e-9 * length:
        azimuth = VIEW[1]
    else:
        azimuth = float(np.degrees(np.arctan2(direction[1], direction[0])))
    return elevation, azimuth


def _value_norm(values):
    from matplotlib.colors import Normalize

    values = np.asarray(values, dtype=float)
    finite = values[np.isfinite(values)]
    top = float(finite.max()) if finite.size else 1.0
    return Normalize(vmin=0.0, vmax=top if top > 0 else 1.0)


def _contact_y(res) -> float:
    """The y of the section plane: the middle of the overlap of the objects' y ranges."""
    pts, obj = res.rest_positions, res["object_index"]
    lows = [pts[obj == b, 1].min() for b in range(len(res.names))]
    highs = [pts[obj == b, 1].max() for b in range(len(res.names))]
    lo, hi = max(lows), min(highs)
    if lo > hi:
        lo, hi = pts[:, 1].min(), pts[:, 1].max()
    return float((lo + hi) / 2.0)


def section_segments(points: np.ndarray, faces: np.ndarray, y: float) -> np.ndarray:
    """The segments where the triangles ``points[faces]`` cross the plane ``y = const``.

    Returns ``(s, 2, 3)`` float: each row the two ends of one segment. Vertices exactly on the
    plane count as above it, so no triangle gives a degenerate segment.
    """
    if not len(faces):
        return np.zeros((0, 2, 3))
    tri = points[faces]  # (f, 3, 3)
    side = tri[:, :, 1] >= y
    count = side.sum(axis=1)
    crossing = (count == 1) | (count == 2)
    tri, side = tri[crossing], side[crossing]
    # the lone vertex (the one on the side of the minority) and the two others
    lone_is_up = side.sum(axis=1) == 1
    lone = np.where(lone_is_up[:, None], side, ~side)
    lone_index = np.argmax(lone, axis=1)
    rows = np.arange(len(tri))
    a = tri[rows, lone_index]
    b = tri[rows, (lone_index + 1) % 3]
    c = tri[rows, (lone_index + 2) % 3]

    def cut(p, q):
        t = (y - p[:, 1]) / (q[:, 1] - p[:, 1])
        return p + t[:, None] * (q - p)

    return np.stack((cut(a, b), cut(a, c)), axis=1)


def draw_section(data, ax=None, *, y: float | None = None):
    """The cross-section through the contact in the x-z plane: every object's surface before
    (dashed) and after (solid), as the paper's side views of Figures 5-7.

    Parameters
    ----------
    data : Results or RunResult
    ax : matplotlib Axes, optional
    y : float, optional
        The plane ``y = const``; by default the middle of the objects' common y range.

    Returns
    -------
    list of LineCollection
        Before and after for each object, in that order.
    """
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D

    res = _as_results(data)
    if ax is None:
        _, ax = _new_axes()
    if y is None:
        y = _contact_y(res)
    faces, face_object = res["faces"], res["face_object"]
    drawn, handles, everything = [], [], []
    for b, name in enumerate(res.names):
        own = faces[face_object == b]
        colour = _COLOURS[b % len(_COLOURS)]
        for points, style, width, label in (
            (res.rest_positions, "--", 1.0, "before"),
            (res.positions, "-", 1.6, "after"),
        ):
            segments = section_segments(points, own, y)[:, :, [0, 2]]
            everything.append(segments.reshape(-1, 2))
            lines = LineCollection(segments, colors=colour, linestyles=style, linewidths=width)
            ax.add_collection(lines)
            drawn.append(lines)
            handles.append(Line2D([], [], color=colour, linestyle=style, label=f"{name} {label}"))
    stacked = np.vstack(everything) if everything else np.zeros((0, 2))
    if len(stacked):
        lo, hi = stacked.min(axis=0), stacked.max(axis=0)
        pad = 0.05 * float((hi - lo).max() or 1.0)
        ax.set_xlim(lo[0] - pad, hi[0] + pad)
        ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x")
    ax.set_ylabel("z")
    ax.set_title(f"section y = {y:.4g}: before (dashed), after (solid)")
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize="small")
    return drawn


def draw_displacement(data, ax=None, *, cmap="viridis", objects=None, view=None, colorbar=True):
    """The deformed surfaces coloured by the displacement magnitude ``|chi1 - P|``.

    Parameters
    ----------
    data : Results or RunResult
    ax : Axes3D, optional
    objects : sequence of int, optional
        Only these objects (default all); the colour scale is always that of all nodes.
    view : (elevation, azimuth), optional
    colorbar : bool

    Returns
    -------
    (list of Poly3DCollection, Colorbar or None)
    """
    from matplotlib.cm import ScalarMappable

    res = _as_results(data)
    if ax is None:
        _, ax = _new_axes("3d")
    magnitude = res.displacement
    drawn = draw_scene(res, "after", ax, values=magnitude, cmap=cmap, alpha=1.0,
                       objects=objects, view=view)  # fmt: skip
    bar = None
    if colorbar:
        mappable = ScalarMappable(norm=_value_norm(magnitude), cmap=cmap)
        bar = ax.figure.colorbar(mappable, ax=ax, shrink=0.6, label="|chi1 - P|")
    chosen = range(len(res.names)) if objects is None else objects
    own = np.isin(res["object_index"], list(chosen))
    top = float(np.nanmax(magnitude[own])) if own.any() else 0.0
    names = ", ".join(res.names[b] for b in chosen)
    ax.set_title(f"{names}\ndisplacement, max {top:.4g}", pad=18)
    return drawn, bar


def _draw_displacement_figure(res, figure) -> None:
    """One panel per object (at most 3), each seen from the side of its contact."""
    count = min(len(res.names), 3)
    axes = [figure.add_subplot(1, count, b + 1, projection="3d") for b in range(count)]
    for b, ax in enumerate(axes):
        draw_displacement(res, ax, objects=[b], view=contact_view(res, b),
                          colorbar=b == count - 1)  # fmt: skip


def _positive_or_nan(values: np.ndarray) -> np.ndarray:
    values = np.asarray(values, dtype=float).copy()
    values[~(values > 0)] = np.nan
    return values


def draw_convergence(data, axes=None):
    """Per-round curves: max penetration, max force, penetrating count, alpha.

    Parameters
    ----------
    data : Results or RunResult
    axes : sequence of 4 matplotlib Axes, optional
        A 2 x 2 grid is made without them.

    Returns
    -------
    dict of str -> list of Line2D
        By panel: ``"max_penetration"``, ``"max_force"``, ``"penetrating"``, ``"alpha"``.
    """
    res = _as_results(data)
    history = res.history
    if axes is None:
        figure, first = _new_axes()
        figure.delaxes(first)
        grid = figure.subplots(2, 2, sharex=True)
        axes = grid.ravel()
        figure.subplots_adjust(hspace=0.3, wspace=0.3)
    axes = list(axes)
    rounds = history.get("round", np.arange(len(history.get("max_penetration", []))))
    eps1, eps2 = res.report.get("eps1"), res.report.get("eps2")
    panels = (
        ("max_penetration", ("max_penetration",), "max penetration depth", True, eps1),
        ("max_force", ("max_force", "max_force_all"), "max force", True, eps2),
        ("penetrating", ("penetrating",), "penetrating vertices", False, None),
        ("alpha", ("alpha",), "alpha (step size)", True, None),
    )
    drawn = {}
    for i, (ax, (panel, fields, title, log, threshold)) in enumerate(
        zip(axes, panels, strict=False)
    ):
        lines = []
        for name in fields:
            if name not in history:
                continue
            values = np.asarray(history[name], dtype=float)
            shown = _positive_or_nan(values) if log else values
            label = {"max_force": "mobile nodes", "max_force_all": "all nodes"}.get(name, name)
            lines.extend(ax.plot(rounds, shown, marker="." if len(rounds) < 60 else None,
                                 label=label))  # fmt: skip
            if log and np.isfinite(shown).any():
                ax.set_yscale("log")
        if threshold is not None and log:
            lines.append(ax.axhline(threshold, color="grey", linestyle=":", label="threshold"))
        if len(lines) > 1:
            ax.legend(fontsize="small")
        ax.set_title(title)
        if i >= 2:
            ax.set_xlabel("round")
        ax.grid(True, alpha=0.3)
        drawn[panel] = lines
    status = res.report.get("status")
    if status is not None:
        axes[0].figure.suptitle(f"{status} after {res.report.get('rounds')} rounds")
    return drawn


def write_figures(data, out_dir: str | os.PathLike) -> dict[str, Path]:
    """Write the five figures of :data:`FIGURE_FILES` into ``out_dir`` (created if needed).

        ``scene_before.png`` / ``scene_after.png``: 3D views of the rest and deformed surfaces;
        ``section.png``: the x-z section through the contact, before dashed and after solid;
        ``displacement.png``: the deformed surfaces coloured by ``|chi1 - P|``, one panel per object
    (up to three), each seen from the side of its contact;
        ``convergence.png``: the per-round curves. Each is :data:`FIGURE_SIZE` at :data:`DPI`.

        Returns
        -------
        dict of str -> Path
            File name -> path written.
    """
    res = _as_results(data)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = {}
    jobs = (
        ("scene_before.png", "3d", lambda ax: draw_scene(res, "before", ax)),
        ("scene_after.png", "3d", lambda ax: draw_scene(res, "after", ax)),
        ("section.png", None, lambda ax: draw_section(res, ax)),
        ("displacement.png", None, "displacement"),
        ("convergence.png", None, "convergence"),
    )
    for name, projection, draw in jobs:
        figure, ax = _new_axes(projection)
        if draw == "convergence":
            figure.delaxes(ax)
            draw_convergence(res, figure.subplots(2, 2, sharex=True).ravel())
            figure.subplots_adjust(hspace=0.3, wspace=0.3)
        elif draw == "displacement":
            figure.delaxes(ax)
            _draw_displacement_figure(res, figure)
        else:
            draw(ax)
        figure.savefig(out / name, dpi=DPI)
        written[name] = out / name
    return written
