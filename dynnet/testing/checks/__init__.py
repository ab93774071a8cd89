"""Invariant checks recomputed from a saved state, independently of the engine code.

Everything here is derived again from the arrays of ``state.npz`` (docs/results-format.md) and
the paper's text (section 2.11 for the forces): this module does not import
``dynnet.formulas``, ``dynnet.solve.engines``, ``dynnet.contact`` or ``dynnet.solve.scheduler``, so
a bug there cannot hide itself. The geometry (winding numbers, point-triangle distances,
segment-triangle crossings) is plain numpy written for this module.

The checks (each returns a :class:`CheckResult`; each ``assert_*`` variant raises
``AssertionError`` naming the worst node and the numbers):

* :func:`fixed_nodes_unmoved`: ``positions == rest_positions`` exactly where ``status == 0``.
* :func:`free_nodes_balanced`: the total force (:func:`forces`) on every mobile node is below eps2.
* :func:`action_equals_reaction`: Newton's third law across each contact.
* :func:`contacts_closed`: contact forces are >= 0 and act only where the bodies touch.
* :func:`no_vertex_inside`: no surface vertex deeper than eps1 inside another object's deformed
  surface (generalized winding number, exact distance).
* :func:`surface_crossings`: edge-triangle crossings between objects and the intersection volume
  (informational unless limits are given).

:func:`check_all` runs them all into a :class:`Report`.

>>> import numpy as np
>>> state = two_node_spring(k=2.0, stretch=(0.1, 0.0, 0.0))
>>> forces(state).total[1]
array([-0.2,  0. ,  0. ])
>>> fixed_nodes_unmoved(state).ok, free_nodes_balanced(state).ok
(True, False)

One module each: :mod:`~dynnet.testing.checks.result`, :mod:`~dynnet.testing.checks.state`,
:mod:`~dynnet.testing.checks.forces`, :mod:`~dynnet.testing.checks.contacts`,
:mod:`~dynnet.testing.checks.geometry`, :mod:`~dynnet.testing.checks.surfaces`,
:mod:`~dynnet.testing.checks.report`; every name is importable from ``dynnet.testing.checks`` as
well.
"""

from __future__ import annotations

from dynnet.testing.checks.contacts import (
    action_equals_reaction,
    assert_action_equals_reaction,
    assert_contacts_closed,
    contacts_closed,
)
from dynnet.testing.checks.forces import (
    Forces,
    assert_fixed_nodes_unmoved,
    assert_free_nodes_balanced,
    fixed_nodes_unmoved,
    forces,
    free_nodes_balanced,
    stiffness_matrix,
)
from dynnet.testing.checks.geometry import _surface_edges as _surface_edges
from dynnet.testing.checks.geometry import (
    point_mesh_distance,
    segments_cross_triangles,
    winding_numbers,
)
from dynnet.testing.checks.report import Report, assert_all, check_all
from dynnet.testing.checks.result import CheckResult
from dynnet.testing.checks.state import _S as _S
from dynnet.testing.checks.state import (
    default_tolerances,
    load_state,
    mean_edge_length,
    state_from_run,
    two_node_spring,
)
from dynnet.testing.checks.surfaces import (
    assert_no_surface_crossings,
    assert_no_vertex_inside,
    no_vertex_inside,
    surface_crossings,
)

__all__ = [
    "CheckResult",
    "Forces",
    "Report",
    "action_equals_reaction",
    "assert_action_equals_reaction",
    "assert_all",
    "assert_contacts_closed",
    "assert_fixed_nodes_unmoved",
    "assert_free_nodes_balanced",
    "assert_no_surface_crossings",
    "assert_no_vertex_inside",
    "check_all",
    "contacts_closed",
    "default_tolerances",
    "fixed_nodes_unmoved",
    "forces",
    "free_nodes_balanced",
    "load_state",
    "mean_edge_length",
    "no_vertex_inside",
    "point_mesh_distance",
    "segments_cross_triangles",
    "state_from_run",
    "stiffness_matrix",
    "surface_crossings",
    "two_node_spring",
    "winding_numbers",
]
