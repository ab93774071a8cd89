"""The per-node state every export shows beside the positions (GraphML, VTU, the viewer,
``dynnet inspect``): how many vertices each node corresponds to (``#chi2``, section 2.6), its
depth (section 2.12's measure) and its contact force.

Below :mod:`dynnet.files.export` and :mod:`dynnet.files.vtk_export`, which both use it. Loaded by
the command's start (the export formats): numpy is imported where it is used.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numpy as np

__all__ = ["node_state"]


def node_state(arrays: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Per node, ``(n,)`` each: ``chi2_count``, ``depth`` and ``contact_force`` (0 without a
    contact): what GraphML, the viewer and ``dynnet inspect`` show.

    ``depth`` is the run's own measure of the state (``state.npz``'s ``depth``, the array the
    termination test of section 2.12 took its maximum of, the trace's last record). Without it
    (a network not run, a directory of an older dynnet) it is measured as the two modes do: the
    detector's gap for surface correspondences, the corrected positions for vertex ones."""
    import numpy as np

    from dynnet import formulas

    n = len(arrays["positions"])
    positions = arrays["positions"]
    pairs = arrays["correspondences"]
    vertices, rows = np.unique(pairs[:, 0], return_inverse=True)
    count = np.zeros(n, dtype=np.int64)
    np.add.at(count, pairs[:, 0], 1)
    if "depth" in arrays:
        depth = np.asarray(arrays["depth"], dtype=float)
    elif "contact_vertices" in arrays:
        depth = np.zeros(n)
        depth[arrays["contact_vertices"]] = np.maximum(-arrays["correspondence_gaps"], 0.0)
    else:
        target = np.zeros((len(vertices), 3))
        np.add.at(target, rows, arrays["correspondence_weights"][:, None] * positions[pairs[:, 1]])
        depth = np.zeros(n)
        if len(vertices):
            depth[vertices] = formulas.penetration(
                formulas.penetration_depth(positions[vertices], target)
            )
    force = np.zeros(n)
    if "contact_forces" in arrays:
        force[arrays["contact_vertices"]] = arrays["contact_forces"]
    return {"chi2_count": count, "depth": depth, "contact_force": force}
