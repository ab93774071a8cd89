"""Public helpers for property-testing dynnet and your own detectors and variants.

* hypothesis strategies: :func:`small_networks` (random networks from arrays),
  :func:`penetrating_scenes` and :func:`meshes` (from :mod:`dynnet.testing.scenes`),
  :func:`closed_meshes`, :func:`rotations` and :func:`sharp_scenes` (boxes, spheres and
  cylinders pressed together at edges and corners by a measured depth, from
  :mod:`dynnet.testing.shapes`);
* small fixed scenes: :func:`two_boxes`, :func:`sphere_into_box`, :func:`three_objects`;
* invariant checks that recompute everything from a saved state, independently of the engines
  (:mod:`dynnet.testing.checks`): fixed nodes unmoved, free nodes balanced, action = reaction,
  contacts closed, no vertex inside another body, surface crossings; :func:`check_all`;
* the certificate every run ends with (:mod:`dynnet.certificate`) as a check of its own:
  :func:`certificate_of`, :func:`assert_certified`.

docs/testing.md has an example property test to copy.
"""

from dynnet.testing.certified import assert_certified, certificate_of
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
)
from dynnet.testing.checks.geometry import point_mesh_distance, winding_numbers
from dynnet.testing.checks.report import Report, assert_all, check_all
from dynnet.testing.checks.result import CheckResult
from dynnet.testing.checks.state import load_state, state_from_run
from dynnet.testing.checks.surfaces import (
    assert_no_surface_crossings,
    assert_no_vertex_inside,
    no_vertex_inside,
    surface_crossings,
)

#: the names that need hypothesis (a test dependency), imported on first use, so the checks
#: work without it and ``dynnet run`` does not pay for importing it
_LAZY = {
    "ClosedMesh": "dynnet.testing.shapes",
    "SharpScene": "dynnet.testing.shapes",
    "closed_meshes": "dynnet.testing.shapes",
    "rotations": "dynnet.testing.shapes",
    "sharp_scenes": "dynnet.testing.shapes",
    "meshes": "dynnet.testing.scenes",
    "penetrating_scenes": "dynnet.testing.scenes",
    "sphere_into_box": "dynnet.testing.scenes",
    "three_objects": "dynnet.testing.scenes",
    "two_boxes": "dynnet.testing.scenes",
    "NetworkCase": "dynnet.testing.strategies",
    "ProximityDetector": "dynnet.testing.strategies",
    "small_networks": "dynnet.testing.strategies",
}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'dynnet.testing' has no attribute {name!r}")


__all__ = [
    "CheckResult", "ClosedMesh", "Forces", "NetworkCase", "ProximityDetector", "Report",
    "SharpScene", "closed_meshes", "rotations", "sharp_scenes",
    "action_equals_reaction", "assert_action_equals_reaction", "assert_all",
    "assert_certified", "assert_contacts_closed", "assert_fixed_nodes_unmoved",
    "assert_free_nodes_balanced", "assert_no_surface_crossings", "assert_no_vertex_inside",
    "certificate_of", "check_all", "contacts_closed",
    "fixed_nodes_unmoved", "forces", "free_nodes_balanced", "load_state", "meshes",
    "no_vertex_inside", "penetrating_scenes", "point_mesh_distance", "small_networks",
    "sphere_into_box", "state_from_run", "surface_crossings", "three_objects", "two_boxes",
    "winding_numbers",
]  # fmt: skip
