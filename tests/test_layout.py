"""The package's layout changes without breaking an import (issue 12, point 4).

Every module path that existed before the regrouping still imports, every name the split modules
(``dynnet.meshes``, ``dynnet.collision.geometry``) offered is still there and is the very object
its new home defines, and a module moved to a subpackage is the same module object under its old
path (so ``monkeypatch.setattr("dynnet.old.name", ...)`` and pickles naming the old path work).
"""

from __future__ import annotations

import importlib
import inspect
import pickle
import types

import pytest

import dynnet

#: Every module of the package before the regrouping (``dynnet.__main__`` runs the command line).
OLD_MODULES = [
    "dynnet.atomic", "dynnet.certificate", "dynnet.certificate.certificate",
    "dynnet.certificate.geometry", "dynnet.checkpoint", "dynnet.cli", "dynnet.collision",
    "dynnet.collision.base", "dynnet.collision.detectors", "dynnet.collision.geometry",
    "dynnet.collision.surface", "dynnet.contact", "dynnet.contact.force",
    "dynnet.contact.transmitted", "dynnet.diagnostics", "dynnet.direct", "dynnet.drawing",
    "dynnet.drawing._canvas", "dynnet.drawing.convergence", "dynnet.drawing.figures",
    "dynnet.drawing.meshes", "dynnet.drawing.network", "dynnet.drawing.parallel",
    "dynnet.drawing.rounds", "dynnet.edges", "dynnet.edges.external", "dynnet.edges.internal",
    "dynnet.engines", "dynnet.engines.object", "dynnet.engines.vectorized", "dynnet.errors",
    "dynnet.explain", "dynnet.export", "dynnet.formulas", "dynnet.inspection", "dynnet.limits",
    "dynnet.material", "dynnet.mesh_checks", "dynnet.meshes", "dynnet.modes", "dynnet.network",
    "dynnet.nodes", "dynnet.nodes.node", "dynnet.regions", "dynnet.results", "dynnet.scenarios",
    "dynnet.scenarios.loader", "dynnet.scheduler", "dynnet.stability", "dynnet.summary",
    "dynnet.testing", "dynnet.testing.certified", "dynnet.testing.checks", "dynnet.testing.scenes",
    "dynnet.testing.shapes", "dynnet.testing.strategies", "dynnet.trace", "dynnet.viewer",
    "dynnet.vocabulary",
]  # fmt: skip

#: The names ``dynnet.meshes`` defined when it was one file -> the module that defines each now.
MESHES = {
    "dynnet.meshes.primitives": ["uv_sphere", "subdivided_box", "cylinder"],
    "dynnet.meshes.interior": ["interior_grid", "interior_random", "_surface_distance"],
    "dynnet.meshes.internal_edges": [
        "edges_from_faces", "edges_within_distance", "tetrahedra", "edges_from_tetrahedra",
    ],
    "dynnet.meshes.fixed": ["FixedSpec", "fixed_mask"],
    "dynnet.meshes.assembly": ["EdgeRule", "Body", "Assembly", "assemble"],
    "dynnet.meshes.paper": [
        "PAPER_SPHERE_RADIUS", "PAPER_CUBE_EDGE", "PAPER_CUBE_CENTRE", "PAPER_SPHERE_CENTRE",
        "PAPER_INTERIOR_SPACING", "PAPER_INTERIOR_MARGIN", "paper_sphere", "paper_cube",
        "paper_scene",
    ],
}  # fmt: skip

#: The same for ``dynnet.collision.geometry`` (with the private names other modules, benchmarks
#: and tests reach for).
GEOMETRY = {
    "dynnet.collision.geometry._inputs": ["_CHUNK_PAIRS", "_compact", "_mesh_args"],
    "dynnet.collision.geometry.backends": [
        "IGL_THREADS", "available_backends", "_igl_fast_winding", "_igl_point_mesh_distance",
    ],
    "dynnet.collision.geometry.winding": [
        "WINDING_TOLERANCE", "winding_number_exact", "winding_number", "winding_crossings",
        "_crossings",
    ],
    "dynnet.collision.geometry.inside": [
        "INSIDE_BACKENDS", "bounding_box", "in_box", "inside", "is_closed", "resolve_backend",
        "inside_compact",
    ],
    "dynnet.collision.geometry.closest": [
        "DISTANCE_TOLERANCE", "point_triangle_closest", "closest_points_brute_force",
        "closest_points_on_triangles",
    ],
}  # fmt: skip

#: The same for ``dynnet.testing.checks`` (split by devtools/relayout2/split.py).
CHECKS = {
    "dynnet.testing.checks.result": [
        "CheckResult",
    ],
    "dynnet.testing.checks.state": [
        "load_state", "state_from_run", "_S", "mean_edge_length", "default_tolerances",
        "two_node_spring",
    ],
    "dynnet.testing.checks.forces": [
        "Forces", "fixed_nodes_unmoved", "assert_fixed_nodes_unmoved", "stiffness_matrix", "forces",
        "free_nodes_balanced", "assert_free_nodes_balanced",
    ],
    "dynnet.testing.checks.contacts": [
        "action_equals_reaction", "assert_action_equals_reaction", "contacts_closed",
        "assert_contacts_closed",
    ],
    "dynnet.testing.checks.geometry": [
        "winding_numbers", "point_mesh_distance", "segments_cross_triangles", "_surface_edges",
    ],
    "dynnet.testing.checks.surfaces": [
        "no_vertex_inside", "assert_no_vertex_inside", "surface_crossings",
        "assert_no_surface_crossings",
    ],
    "dynnet.testing.checks.report": [
        "Report", "check_all", "assert_all",
    ],
}  # fmt: skip

#: The same for ``dynnet.collision.surface`` (split by devtools/relayout2/split.py).
SURFACE = {
    "dynnet.collision.surface.closest": [
        "TIE_TOLERANCE", "_closest_points",
    ],
    "dynnet.collision.surface.normals": [
        "FEATURE_TOLERANCE", "DIRECTION_TOLERANCE", "NORMALS", "SMOOTHING", "_adjacency",
        "_smooth_normals",
    ],
    "dynnet.collision.surface.lists": [
        "SKIN_FRACTION",
    ],
    "dynnet.collision.surface.detector": [
        "DEEP", "SurfacePointDetector",
    ],
}  # fmt: skip

#: The same for ``dynnet.scenarios.loader`` (split by devtools/relayout2/split.py).
LOADER = {
    "dynnet.scenarios.loader.values": [
        "_fail", "_suggest", "_check_keys", "_is_number",
    ],
    "dynnet.scenarios.loader.solver": [
        "DETECTOR_KINDS", "solver_keys", "default_engine", "detector_classes",
    ],
    "dynnet.scenarios.loader.objects": [
        "MESH_PRIMITIVES", "ObjectSpec", "OverlapMove", "_tidy",
    ],
    "dynnet.scenarios.loader.scenario": [
        "Scenario", "parse_scenario",
    ],
    "dynnet.scenarios.loader.builtin": [
        "builtin_scenarios", "builtin_source", "load_scenario",
    ],
    "dynnet.scenarios.loader.toml_writer": [
        "to_toml",
    ],
}  # fmt: skip

#: A module moved into a subpackage: old path -> new path, and one name it defines (filled in by
#: the regrouping, which moves the files; empty while every module is where it was).
MOVED: dict[str, tuple[str, str]] = {
    "dynnet.runner": ("dynnet.solve.runner", "run"),
    "dynnet.scheduler": ("dynnet.solve.scheduler", "StabilityWarning"),
    "dynnet.engines": ("dynnet.solve.engines", "ROUND_ENGINES"),
    "dynnet.records": ("dynnet.solve.records", "STATUSES"),
    "dynnet.measures": ("dynnet.solve.measures", "penetrations"),
    "dynnet.laplacian": ("dynnet.solve.laplacian", "weighted_laplacian"),
    "dynnet.multilevel": ("dynnet.solve.multilevel", "COARSEST_NODES"),
    "dynnet.modes": ("dynnet.solve.modes", "resolve"),
    "dynnet.stability": ("dynnet.solve.stability", "Spectrum"),
    "dynnet.direct": ("dynnet.solve.direct", "METHODS"),
    "dynnet.diagnostics": ("dynnet.solve.diagnostics", "SetupWarning"),
    "dynnet.results": ("dynnet.files.results", "FORMAT_NAME"),
    "dynnet.checkpoint": ("dynnet.files.checkpoint", "CHECKPOINT"),
    "dynnet.trace": ("dynnet.files.trace", "TRACE_FILE"),
    "dynnet.summary": ("dynnet.files.summary", "TOP"),
    "dynnet.export": ("dynnet.files.export", "GRAPH_FORMATS"),
    "dynnet.vtk_export": ("dynnet.files.vtk_export", "POINT_FIELDS"),
    "dynnet.atomic": ("dynnet.files.atomic", "write_atomically"),
}  # fmt: skip


@pytest.mark.parametrize("path", OLD_MODULES)
def test_every_module_path_of_before_the_regrouping_still_imports(path):
    module = importlib.import_module(path)
    assert isinstance(module, types.ModuleType)


@pytest.mark.parametrize(
    "old, homes",
    [
        ("dynnet.meshes", MESHES),
        ("dynnet.collision.geometry", GEOMETRY),
        ("dynnet.testing.checks", CHECKS),
        ("dynnet.collision.surface", SURFACE),
        ("dynnet.scenarios.loader", LOADER),
    ],
)
def test_a_split_module_still_offers_every_name_as_the_object_its_new_home_defines(old, homes):
    before = importlib.import_module(old)
    for home_path, names in homes.items():
        home = importlib.import_module(home_path)
        for name in names:
            value = getattr(home, name)
            assert getattr(before, name) is value, f"{old}.{name}"
            if inspect.isfunction(value) or inspect.isclass(value):
                assert value.__module__ == home_path, f"{name} is defined in {value.__module__}"
    public = {name for names in homes.values() for name in names if not name.startswith("_")}
    assert set(before.__all__) <= public


@pytest.mark.parametrize("old", sorted(MOVED))
def test_a_moved_module_is_the_same_object_under_its_old_path(old, monkeypatch):
    new, name = MOVED[old]
    module = importlib.import_module(new)
    assert importlib.import_module(old) is module
    assert pickle.loads(f"c{old}\n{name}\n.".encode()) is getattr(module, name)
    sentinel = object()
    if old.split(".")[1] in dynnet.__all__:  # "dynnet.explain.X" names the function's attribute,
        monkeypatch.setattr(importlib.import_module(old), name, sentinel)  # as before the move
    else:
        monkeypatch.setattr(f"{old}.{name}", sentinel)
    assert getattr(module, name) is sentinel
