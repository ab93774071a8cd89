"""The objects' surfaces: the scene before and after in 3D, a section through the contact,
displacement colour (the views of the paper's Figures 5-7)."""

from __future__ import annotations

import numpy as np

from dynnet.drawing._canvas import VIEW, as_results, equal_3d, new_axes, object_colour, value_norm

__all__ = [
    "contact_view", "contact_window", "contact_y", "draw_displacement", "draw_displacement_panels",
    "draw_scene", "draw_section", "draw_section_panels", "section_segments",
]  # fmt: skip


def draw_scene(
    data, which: str = "after", ax=None, *, values=None, cmap="viridis", alpha=0.9,
    objects=None, view=None, positions=None, vmax=None, axis=True,
):  # fmt: skip
    """The objects' surfaces in 3D, before (rest positions ``P``) or after (final ``chi1``).

    Parameters
    ----------
    data : Results, RunResult or results directory
    which : {"before", "after"}
    ax : mpl_toolkits.mplot3d.Axes3D, optional
    values : (N,) float, optional
        Colour the faces by the mean of their vertices' values (e.g. displacement) instead of
        one colour per object; the colour scale runs from 0 to ``vmax``.
    alpha : float or sequence of float
        Opacity, one for all objects or one per object (translucent objects show what is inside).
    objects : sequence of int, optional
        Draw only these objects (default all).
    view : (elevation, azimuth), optional
        In degrees; default :data:`VIEW`.
    positions : (N, 3) float, optional
        Draw these positions instead (e.g. one round of a trace); ``which`` is then the title.
    vmax : float, optional
        Top of the colour scale (default the largest of ``values``).
    axis : bool
        Draw the 3D axes (panes, ticks); False is cheaper and cleaner.

    Returns
    -------
    list of Poly3DCollection
        One per object drawn.
    """
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    res = as_results(data)
    if positions is None:
        if which not in ("before", "after"):
            raise ValueError(f"which = {which!r}: must be 'before' or 'after'")
        points = res.rest_positions if which == "before" else res.positions
    else:
        points = np.asarray(positions, dtype=float)
    if ax is None:
        _, ax = new_axes("3d")
    faces, face_object = res["faces"], res["face_object"]
    colour_map = norm = None
    if values is not None:
        from matplotlib import colormaps

        colour_map = colormaps[cmap] if isinstance(cmap, str) else cmap
        norm = value_norm(values, vmax)
        values = np.asarray(values, dtype=float)
    opacity = np.broadcast_to(np.asarray(alpha, dtype=float), (len(res.names),))
    drawn = []
    chosen = range(len(res.names)) if objects is None else [int(b) for b in objects]
    for b in chosen:
        own = faces[face_object == b]
        if not len(own):
            continue
        collection = Poly3DCollection(points[own], linewidths=0.1, alpha=float(opacity[b]))
        if values is None:
            collection.set_facecolor(object_colour(b))
            collection.set_edgecolor("#333333")
        else:
            colours = colour_map(norm(values[own].mean(axis=1)))
            collection.set_facecolor(colours)
            collection.set_edgecolor(colours)
        collection.set_label(res.names[b])
        ax.add_collection3d(collection)
        drawn.append(collection)
    on = np.isin(face_object, list(chosen))
    shown = points[np.unique(faces[on])] if on.any() else points
    equal_3d(ax, shown, axis=axis)
    ax.view_init(*(VIEW if view is None else view))
    ax.set_title(f"{which}: " + ", ".join(res.names[b] for b in chosen))
    return drawn


def contact_view(data, obj: int) -> tuple[float, float]:
    """A view (elevation, azimuth) of object ``obj`` from the side of the other objects, so its
    contact region faces the camera (elevation clamped to +-60 degrees)."""
    res = as_results(data)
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


def contact_y(res) -> float:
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


def draw_section(data, ax=None, *, y: float | None = None, positions=None,
                 label: str = "after", legend: bool = True):  # fmt: skip
    """The cross-section through the contact in the x-z plane: every object's surface before
    (dashed) and after (solid), as the paper's side views of Figures 5-7.

    Parameters
    ----------
    data : Results, RunResult or results directory
    ax : matplotlib Axes, optional
    y : float, optional
        The plane ``y = const``; by default the middle of the objects' common y range.
    positions : (N, 3) float, optional
        Draw these positions as the solid line instead of the final ones (e.g. one round of a
        trace), called ``label`` in the legend.
    legend : bool

    Returns
    -------
    list of LineCollection
        Before and after (or ``positions``) for each object, in that order.
    """
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D

    res = as_results(data)
    if ax is None:
        _, ax = new_axes()
    if y is None:
        y = contact_y(res)
    solid = res.positions if positions is None else np.asarray(positions, dtype=float)
    faces, face_object = res["faces"], res["face_object"]
    drawn, handles, everything = [], [], []
    for b, name in enumerate(res.names):
        own = faces[face_object == b]
        colour = object_colour(b)
        for points, style, width, state in (
            (res.rest_positions, "--", 1.0, "before"),
            (solid, "-", 1.6, label),
        ):
            segments = section_segments(points, own, y)[:, :, [0, 2]]
            everything.append(segments.reshape(-1, 2))
            lines = LineCollection(segments, colors=colour, linestyles=style, linewidths=width)
            ax.add_collection(lines)
            drawn.append(lines)
            handles.append(Line2D([], [], color=colour, linestyle=style, label=f"{name} {state}"))
    stacked = np.vstack(everything) if everything else np.zeros((0, 2))
    if len(stacked):
        lo, hi = stacked.min(axis=0), stacked.max(axis=0)
        pad = 0.05 * float((hi - lo).max() or 1.0)
        ax.set_xlim(lo[0] - pad, hi[0] + pad)
        ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x")
    ax.set_ylabel("z")
    ax.set_title(f"section y = {y:.4g}: before (dashed), {label} (solid)")
    if legend:
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize="small")
    return drawn


def contact_window(res, pad: float = 0.25) -> tuple[float, float, float, float] | None:
    """The x-z box ``(x0, x1, z0, z1)`` around the contact: the vertices in contact (non-empty
    ``chi2``) at rest and after, padded by ``pad`` of its size on each side; the vertices that
    moved most (a fifth of the largest displacement or more) when nothing is in contact; None
    when nothing moved either."""
    pairs = res["correspondences"].reshape(-1, 2)
    if len(pairs):
        near = np.unique(pairs[:, 0])
    else:
        moved = res.displacement
        top = float(np.nanmax(moved, initial=0.0))
        if not top > 0:
            return None
        near = np.flatnonzero(moved >= 0.2 * top)
    xz = np.vstack((res.rest_positions[near], res.positions[near]))[:, [0, 2]]
    lo, hi = xz.min(axis=0), xz.max(axis=0)
    size = np.maximum(hi - lo, 0.05 * float(max((hi - lo).max(), 1e-9)))
    lo, hi = lo - pad * size, hi + pad * size
    return (float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1]))


def draw_section_panels(data, figure):
    """``section.png``: the section of :func:`draw_section` whole (left) and zoomed on the
    :func:`contact_window` (right, the window outlined on the left), one legend below. Returns
    the two Axes."""
    from matplotlib.patches import Rectangle

    res = as_results(data)
    left, right = figure.subplots(1, 2, width_ratios=(1.0, 1.8))
    figure.subplots_adjust(left=0.06, right=0.98, bottom=0.12, top=0.9, wspace=0.15)
    draw_section(res, left, legend=False)
    draw_section(res, right, legend=False)
    window = contact_window(res)
    y = left.get_title().split(":")[0]
    left.set_title("whole", y=1.0)
    if window is None:
        right.set_title("zoomed on the contact: nothing moved", y=1.0)
    else:
        x0, x1, z0, z1 = window
        right.set_xlim(x0, x1)
        right.set_ylim(z0, z1)
        right.set_title("zoomed on the contact (the box on the left)", y=1.0)
        left.add_patch(Rectangle((x0, z0), x1 - x0, z1 - z0, fill=False, edgecolor="black",
                                 linewidth=0.8, linestyle="-."))  # fmt: skip
    handles, labels = [], []
    for line in left.collections:
        style = line.get_linestyle()[0]
        handles.append(_legend_line(line.get_colors()[0], style))
    labels = [f"{name} {state}" for name in res.names for state in ("before", "after")]
    figure.legend(handles, labels, loc="lower center", ncol=min(len(labels), 4), frameon=False,
                  fontsize="small")  # fmt: skip
    figure.suptitle(f"{y}: the objects' outlines before (dashed, rest positions P) and after "
                    "(solid, final chi1)", fontsize="medium")  # fmt: skip
    return left, right


def _legend_line(colour, style):
    from matplotlib.lines import Line2D

    dashed = style[1] is not None and len(style[1]) > 0
    return Line2D([], [], color=colour, linestyle="--" if dashed else "-")


def draw_displacement(data, ax=None, *, cmap="viridis", objects=None, view=None, colorbar=True,
                      axis=True):  # fmt: skip
    """The deformed surfaces coloured by the displacement magnitude ``|chi1 - P|``.

    Parameters
    ----------
    data : Results, RunResult or results directory
    ax : Axes3D, optional
    objects : sequence of int, optional
        Only these objects (default all); the colour scale runs from 0 to their largest
        displacement.
    view : (elevation, azimuth), optional
    colorbar : bool
    axis : bool
        Draw the 3D axes.

    Returns
    -------
    (list of Poly3DCollection, Colorbar or None)
    """
    from matplotlib.cm import ScalarMappable

    res = as_results(data)
    if ax is None:
        _, ax = new_axes("3d")
    magnitude = res.displacement
    chosen = range(len(res.names)) if objects is None else [int(b) for b in objects]
    own = np.isin(res["object_index"], list(chosen))
    top = float(np.nanmax(magnitude[own])) if own.any() else 0.0
    drawn = draw_scene(res, "after", ax, values=magnitude, cmap=cmap, alpha=1.0, vmax=top,
                       objects=chosen, view=view, axis=axis)  # fmt: skip
    bar = None
    if colorbar:
        mappable = ScalarMappable(norm=value_norm(magnitude, top), cmap=cmap)
        bar = ax.figure.colorbar(mappable, ax=ax, shrink=0.6, label="|chi1 - P|")
    names = ", ".join(res.names[b] for b in chosen)
    ax.set_title(f"{names}\ndisplacement, max {top:.4g}", pad=18)
    return drawn, bar


def draw_displacement_panels(data, figure, *, axis: bool = False):
    """One displacement panel per object (at most 3) on ``figure``, each seen from the side of
    its contact with its own colour scale. Returns the list of what :func:`draw_displacement`
    returned for each panel."""
    res = as_results(data)
    count = min(len(res.names), 3)
    axes = [figure.add_subplot(1, count, b + 1, projection="3d") for b in range(count)]
    return [draw_displacement(res, ax, objects=[b], view=contact_view(res, b), axis=axis)
            for b, ax in enumerate(axes)]  # fmt: skip
