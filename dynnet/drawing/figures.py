"""The figure files of a run: the five that ``dynnet run`` writes, and the fuller set of
``dynnet plot`` (network graph, a node's neighbourhood, the animation of the rounds)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from dynnet.drawing._canvas import DPI, as_results, new_axes, new_figure
from dynnet.drawing.convergence import draw_convergence
from dynnet.drawing.meshes import draw_section_panels
from dynnet.drawing.network import draw_network
from dynnet.drawing.rounds import animate_rounds
from dynnet.drawing.scene import draw_cutaway, draw_displacement_image

__all__ = ["FIGURE_FILES", "PLOT_FILES", "default_node", "plot_run", "write_figures"]

FIGURE_FILES = ("scene_before.png", "scene_after.png", "section.png", "displacement.png",
                "convergence.png")  # fmt: skip
#: what :func:`plot_run` adds (``rounds.gif`` only with ``animate=True``)
PLOT_FILES = ("network.png", "neighbourhood.png", "rounds.gif")
#: zlib level of the PNG files: 1 encodes 3 to 5 times faster than the default 6, files ~15 %
#: larger
PNG_COMPRESSION = 1


def _save(figure, path: Path) -> Path:
    figure.savefig(path, dpi=DPI, pil_kwargs={"compress_level": PNG_COMPRESSION})
    return path


def write_figures(data, out_dir: str | os.PathLike, names=FIGURE_FILES) -> dict[str, Path]:
    """Write the figures of :data:`FIGURE_FILES` (or those of them in ``names``) into
    ``out_dir`` (created if needed).

    ``scene_before.png`` / ``scene_after.png``: the rest and deformed surfaces cut open at the
    section plane (:func:`~dynnet.drawing.scene.draw_cutaway`), fixed faces grey, a scale bar;
    ``section.png``: the x-z section through the contact, before dashed and after solid, whole
    and zoomed on the contact; ``displacement.png``: the deformed surfaces coloured by
    ``|chi1 - P|``, one panel per object (up to three), each seen from the side of its contact;
    ``convergence.png``: the per-round curves, annotated. Each is
    :data:`~dynnet.drawing.FIGURE_SIZE` at :data:`~dynnet.drawing.DPI`.
    :class:`dynnet.drawing.parallel.ParallelFigures` draws them in two processes.

    Returns
    -------
    dict of str -> Path
        File name -> path written.
    """
    unknown = sorted(set(names) - set(FIGURE_FILES))
    if unknown:
        raise ValueError(f"names: {unknown} are not figures of dynnet run ({FIGURE_FILES})")
    res = as_results(data)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return {name: _save(_FIGURES[name](res), out / name) for name in FIGURE_FILES if name in names}


def _scene(which: str):
    def draw(res):
        figure = new_figure()
        ax = figure.add_axes((0.01, 0.02, 0.76, 0.88))
        frame = res.rest_positions[np.unique(res["faces"])]
        if which == "after":
            frame = np.vstack((frame, res.positions[np.unique(res["faces"])]))
        drawn = draw_cutaway(res, which, ax, frame_points=frame)
        where = "" if drawn.cut is None else (f", cut open at y = {drawn.cut:.3g} (the half in "
                                              "front of the plane left out)")  # fmt: skip
        if which == "before":
            title = f"before: the rest positions P{where}"
        else:
            title = f"after: the final positions chi1{where}\n{_run_words(res)}"
        figure.suptitle(title, fontsize="medium")
        return figure

    return draw


def _run_words(res) -> str:
    """'converged after 82 rounds (mode converging, engine vectorized)', from the report."""
    report = res.report
    if report.get("status") is None:
        return ""
    unit = "outer iterations" if report.get("engine") == "direct" else "rounds"
    return (f"{report['status']} after {report.get('rounds')} {unit} (mode "
            f"{report.get('mode')}, engine {report.get('engine')})")  # fmt: skip


def _section(res):
    figure = new_figure()
    draw_section_panels(res, figure)
    return figure


def _displacement(res):
    figure = new_figure()
    count = min(len(res.names), 3)
    for b in range(count):
        ax = figure.add_axes((b / count + 0.01, 0.04, 1 / count - 0.02, 0.86))
        draw_displacement_image(res, b, ax)
    figure.suptitle("displacement |chi1 - P| of each object, seen from the side of its contact "
                    "(its own colour scale)", fontsize="medium")  # fmt: skip
    return figure


def _convergence(res):
    return draw_convergence(res)["max_penetration"][0].figure


#: how each file of :data:`FIGURE_FILES` is drawn: results -> Figure
_FIGURES = {
    "scene_before.png": _scene("before"),
    "scene_after.png": _scene("after"),
    "section.png": _section,
    "displacement.png": _displacement,
    "convergence.png": _convergence,
}


def default_node(data) -> int:
    """The node whose neighbourhood ``dynnet plot`` draws without ``--node``: the contact vertex
    with the largest contact force, else the first vertex with a non-empty ``chi2``, else 0."""
    res = as_results(data)
    if "contact_forces" in res.arrays and len(res["contact_forces"]):
        return int(res["contact_vertices"][int(np.argmax(res["contact_forces"]))])
    pairs = res["correspondences"].reshape(-1, 2)
    return int(pairs[0, 0]) if len(pairs) else 0


def plot_run(directory, out=None, *, node: int | None = None, depth: int = 1,
             animate: bool = False, progress=None) -> dict[str, Path]:  # fmt: skip
    """All the figures of a saved run: :data:`FIGURE_FILES`, the whole network projected onto
    the x-z plane (``network.png``), the neighbourhood of ``node`` to ``depth`` laid out by
    networkx's Kamada-Kawai with the nodes' ids (``neighbourhood.png``), and with
    ``animate=True`` the rounds of the trace (``rounds.gif``, needs ``trace.npz``).

    Parameters
    ----------
    directory : path
        A results directory (``dynnet run ... --out DIR``).
    out : path, optional
        Where to write (default ``directory``).
    node : int, optional
        Default :func:`default_node`.
    progress : callable, optional
        Given to :func:`~dynnet.drawing.rounds.animate_rounds` (one call per frame).

    Returns
    -------
    dict of str -> Path
    """
    res = as_results(directory)
    out = Path(directory if out is None else out)
    written = write_figures(res, out)
    figure, ax = new_axes()
    draw_network(res, ax, layout="xz")
    figure.subplots_adjust(left=0.07, right=0.6)
    written["network.png"] = _save(figure, out / "network.png")
    node = default_node(res) if node is None else int(node)
    figure, ax = new_axes()
    draw_network(res, ax, layout="kamada_kawai", node=node, depth=depth, labels="id")
    figure.subplots_adjust(left=0.03, right=0.6)
    written["neighbourhood.png"] = _save(figure, out / "neighbourhood.png")
    if animate:
        written["rounds.gif"] = animate_rounds(
            res, Path(directory), out / "rounds.gif", progress=progress
        ).path
    return written
