"""Figures of a run: the scene before and after, a section through the contact, displacement
colour, convergence curves (the views of the paper's Figures 5-7), the network as a graph, and
an animation of the rounds from a saved trace.

matplotlib is imported lazily, inside the functions (``import dynnet.drawing`` does not import
it), and only through its object API on the Agg canvas (no pyplot, no global backend change,
nothing shown). Every ``draw_*`` function takes an optional ``ax`` (a new figure is made without
one) and returns what it drew. The data argument ``data`` is a :class:`dynnet.files.results.Results`
(from :func:`dynnet.files.results.read_results`), a :class:`dynnet.RunResult` or a results
directory.

Modules: :mod:`~dynnet.drawing.meshes` (scene, section, displacement),
:mod:`~dynnet.drawing.convergence`, :mod:`~dynnet.drawing.network` (graph),
:mod:`~dynnet.drawing.rounds` (trace, animation), :mod:`~dynnet.drawing.figures` (the files of
``dynnet run`` and ``dynnet plot``).
"""

from dynnet.drawing._canvas import DPI, FIGURE_SIZE, VIEW
from dynnet.drawing.convergence import draw_convergence
from dynnet.drawing.figures import FIGURE_FILES, PLOT_FILES, default_node, plot_run, write_figures
from dynnet.drawing.meshes import (
    contact_view,
    draw_displacement,
    draw_displacement_panels,
    draw_scene,
    draw_section,
    section_segments,
)
from dynnet.drawing.network import NetworkDrawing, draw_network, network_graph, project
from dynnet.drawing.rounds import Animation, animate_rounds, load_trace

__all__ = [
    "DPI", "FIGURE_FILES", "FIGURE_SIZE", "PLOT_FILES", "VIEW", "Animation", "NetworkDrawing",
    "animate_rounds", "contact_view", "default_node", "draw_convergence", "draw_displacement",
    "draw_displacement_panels", "draw_network", "draw_scene", "draw_section", "load_trace",
    "network_graph", "plot_run", "project", "section_segments", "write_figures",
]  # fmt: skip
