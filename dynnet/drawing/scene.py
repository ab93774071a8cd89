"""The scene figures a class can read alone: the objects cut open at the section plane (the front
half removed, so the contact is seen from inside), the fixed regions marked, a scale bar and
the axes' directions; the deformed surfaces coloured by displacement. Painted by
:mod:`dynnet.drawing.render` and shown on plain Axes."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from dynnet.drawing._canvas import VIEW, as_results, new_axes, object_colour, value_norm
from dynnet.drawing.meshes import contact_view, contact_y, section_segments
from dynnet.drawing.render import Camera, render
from dynnet.vocabulary import legend

__all__ = ["SceneDrawing", "draw_cutaway", "draw_displacement_image", "nice_length"]

#: fixed faces are drawn in their object's colour mixed this much with FIXED_GREY: paler
FIXED_MIX = 0.55
FIXED_GREY = np.array([0.85, 0.85, 0.85])
#: the share of the image left free on each side (the scale bar and the arrows go there)
MARGIN = 0.1
#: the rendered image is this many pixels per inch of the Axes (the figure's DPI)
PIXELS_PER_INCH = 100


@dataclass
class SceneDrawing:
    """What :func:`draw_cutaway` drew: the Axes, the image artist, the camera, the faces painted
    (indices into ``faces``), the y of the cut (None: not cut), the cut's edges (LineCollections,
    one per object; with ``which="after"`` the rest positions' dashed ones follow, one per
    object), the scale
    bar's length in scene units."""

    ax: object
    image: object
    camera: object
    faces: np.ndarray
    cut: float | None
    edges: list = field(default_factory=list)
    scale: float = 0.0


def _rgb(colour: str) -> np.ndarray:
    return np.array([int(colour[k : k + 2], 16) for k in (1, 3, 5)], dtype=float) / 255.0


def nice_length(span: float) -> float:
    """A round length (1, 2 or 5 times a power of ten) near a fifth of ``span``."""
    target = max(span / 5.0, 1e-300)
    power = 10.0 ** np.floor(np.log10(target))
    return float(min((1.0, 2.0, 5.0, 10.0), key=lambda m: abs(m * power - target)) * power)


def _axes_pixels(ax) -> tuple[int, int]:
    """The Axes' size in pixels (what the image is rendered at)."""
    figure = ax.figure
    box = ax.get_position()
    width, height = figure.get_size_inches()
    return (max(int(round(box.width * width * PIXELS_PER_INCH)), 16),
            max(int(round(box.height * height * PIXELS_PER_INCH)), 16))  # fmt: skip


def _show(ax, picture: np.ndarray):
    """``picture`` pixel for pixel over the Axes (``figimage``: no resampling, which would cost
    more than painting it), the Axes' data coordinates set to its pixels."""
    figure = ax.figure
    box = ax.get_position()
    width, height = figure.get_size_inches() * PIXELS_PER_INCH
    image = figure.figimage(picture, xo=int(round(box.x0 * width)),
                            yo=int(round(box.y0 * height)), origin="upper", zorder=-1)  # fmt: skip
    ax.set_xlim(0, picture.shape[1])
    ax.set_ylim(picture.shape[0], 0)
    ax.set_axis_off()
    return image


def _surface(res, chosen):
    faces, owner = res["faces"].reshape(-1, 3), res["face_object"]
    keep = np.isin(owner, list(chosen))
    return faces, owner, keep


def draw_cutaway(data, which: str = "after", ax=None, *, cut: bool | float = True, view=None,
                 objects=None, frame_points=None, legend: bool = True):  # fmt: skip
    """The objects before (rest positions ``P``) or after (final ``chi1``), cut open at the
    section plane ``y = const`` of :func:`dynnet.drawing.meshes.contact_y`: the faces on the
    camera's side of the plane are left out, so the inside of the contact shows (before: the
    part of one object inside the other; after: the dent). The cut's edge is drawn in black
    (after: with the rest positions' edge dashed), the fixed faces (all corners with Status 0)
    greyed, a scale bar and the x, y, z directions in the corner.

    Parameters
    ----------
    data : Results, RunResult or results directory
    which : {"before", "after"}
    ax : matplotlib Axes (2D), optional
    cut : bool or float
        True: cut at :func:`~dynnet.drawing.meshes.contact_y`; a float: at that y; False: whole.
    view : (elevation, azimuth), optional
        Default :data:`~dynnet.drawing.VIEW`.
    objects : sequence of int, optional
        Only these objects.
    frame_points : (n, 3) float, optional
        Points the view must hold (default the drawn surfaces' vertices): give the same to two
        figures to draw them at one scale.

    Returns
    -------
    SceneDrawing
    """
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    res = as_results(data)
    if which not in ("before", "after"):
        raise ValueError(f"which = {which!r}: must be 'before' or 'after'")
    points = res.rest_positions if which == "before" else res.positions
    view = VIEW if view is None else tuple(view)
    if ax is None:
        _, ax = new_axes()
    chosen = range(len(res.names)) if objects is None else [int(b) for b in objects]
    faces, owner, keep = _surface(res, chosen)
    width, height = _axes_pixels(ax)
    surface = np.unique(faces[keep])
    frame = points[surface] if frame_points is None else np.asarray(frame_points, dtype=float)
    camera = Camera.fit(frame, view, width, height, margin=MARGIN)
    y = None if cut is False else (contact_y(res) if cut is True else float(cut))
    shown = keep.copy()
    if y is not None:  # leave out the faces on the camera's side of the plane
        towards = Camera._axes(view)[2][1]
        side = (points[faces].mean(axis=1)[:, 1] - y) * np.sign(towards or 1.0)
        shown &= side <= 0
    colours = np.array([_rgb(object_colour(b)) for b in range(len(res.names))])[owner]
    fixed = (res["status"][faces] == 0).all(axis=1)
    colours[fixed] = FIXED_MIX * FIXED_GREY + (1 - FIXED_MIX) * colours[fixed]
    picture = render(points, faces[shown], colours[shown], camera, back_shade=0.8)
    image = _show(ax, picture)
    drawing = SceneDrawing(ax=ax, image=image, camera=camera, faces=np.flatnonzero(shown), cut=y)
    handles = [Patch(color=object_colour(b), label=res.names[b]) for b in chosen]
    handles.append(Patch(facecolor=FIXED_GREY, edgecolor="#888888", label=_fixed_label()))
    if y is not None:
        layers = [(points, "-", 1.6, f"cut at y = {y:.3g}")]
        if which == "after":
            layers.append((res.rest_positions, "--", 1.0, "cut before (rest positions P)"))
        for where, style, width_, label in layers:
            for b in chosen:
                segments = section_segments(where, faces[owner == b], y)
                pixels = camera.pixels(segments.reshape(-1, 3))[:, :2].reshape(-1, 2, 2)
                lines = LineCollection(pixels, colors="black", linestyles=style,
                                       linewidths=width_)  # fmt: skip
                ax.add_collection(lines)
                drawing.edges.append(lines)
            handles.append(Line2D([], [], color="black", linestyle=style, label=label))
    drawing.scale = _scale_bar(ax, camera, frame)
    _direction_arrows(ax, camera)
    if legend:
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.0, 1.0),
                  fontsize="small", frameon=False)  # fmt: skip
    return drawing


def _fixed_label() -> str:
    return legend("fixed")


def _scale_bar(ax, camera, frame: np.ndarray) -> float:
    """A bar of a round length at the lower left, in scene units; returns the length."""
    span = float(np.ptp(np.asarray(frame).reshape(-1, 3), axis=0).max() or 1.0)
    length = nice_length(span)
    pixels = length * camera.scale
    x0, y0 = 0.03 * camera.width, (1 - MARGIN / 4) * camera.height
    ax.plot([x0, x0 + pixels], [y0, y0], color="black", linewidth=3, solid_capstyle="butt")
    ax.text(x0 + pixels / 2, y0 - 8, f"{length:g} (scene units)", ha="center", va="bottom",
            fontsize="small")  # fmt: skip
    return length


def _direction_arrows(ax, camera) -> None:
    """The directions of x, y and z on the screen, as arrows at the lower right."""
    axes = camera._axes(camera.view)
    size = 0.05 * min(camera.width, camera.height)
    origin = np.array([camera.width - 1.6 * size, camera.height - 1.6 * size])
    for k, name in enumerate("xyz"):
        d = np.array([axes[0][k], -axes[1][k]]) * size  # screen right, down
        ax.annotate("", origin + d, origin, arrowprops={"arrowstyle": "->", "lw": 1.0})
        ax.text(*(origin + 1.3 * d), name, ha="center", va="center", fontsize="small")


def draw_displacement_image(data, obj: int, ax=None, *, view=None, cax=None,
                            colorbar: bool = True):  # fmt: skip
    """Object ``obj``'s deformed surface coloured by ``|chi1 - P|`` (its own scale from 0 to its
    largest), seen from ``view`` (default :func:`dynnet.drawing.contact_view`: from the side of
    its contact). The colour bar goes into ``cax``, or below the image in a strip taken from
    ``ax``. Returns ``(SceneDrawing, Colorbar or None)``."""
    from matplotlib import colormaps
    from matplotlib.cm import ScalarMappable

    res = as_results(data)
    if ax is None:
        _, ax = new_axes()
    if colorbar and cax is None:  # before the image is sized to the Axes
        box = ax.get_position()
        cax = ax.figure.add_axes((box.x0 + 0.1 * box.width, box.y0 + 0.08 * box.height,
                                  0.8 * box.width, 0.035 * box.height))  # fmt: skip
        ax.set_position((box.x0, box.y0 + 0.16 * box.height, box.width, 0.84 * box.height))
    view = contact_view(res, obj) if view is None else tuple(view)
    faces, owner, keep = _surface(res, [obj])
    own = faces[keep]
    magnitude = res.displacement
    top = float(np.nanmax(magnitude[np.unique(own)])) if len(own) else 0.0
    norm = value_norm(magnitude, top)
    colours = colormaps["viridis"](norm(magnitude[own].mean(axis=1)))[:, :3]
    width, height = _axes_pixels(ax)
    shown = res.positions[np.unique(own)] if len(own) else res.positions
    camera = Camera.fit(shown, view, width, height, margin=MARGIN)
    picture = render(res.positions, own, colours, camera, edges=False, ambient=0.65)
    image = _show(ax, picture)
    drawing = SceneDrawing(ax=ax, image=image, camera=camera, faces=np.flatnonzero(keep), cut=None)
    drawing.scale = _scale_bar(ax, camera, shown)
    _direction_arrows(ax, camera)
    ax.set_title(f"{res.names[obj]}: max {top:.4g}", y=1.0)
    bar = None
    if colorbar:
        mappable = ScalarMappable(norm=norm, cmap="viridis")
        bar = ax.figure.colorbar(mappable, cax=cax, orientation="horizontal",
                                 label="|chi1 - P| (scene units)")  # fmt: skip
    return drawing, bar
