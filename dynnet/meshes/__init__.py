"""Geometry of the network: meshes, interior points, internal-edge rules and the paper's scene.

Pure array-level code: everything here returns numpy arrays (or trimesh meshes) and knows nothing
about the network classes. :func:`assemble` turns a list of :class:`Body` into the arrays a network
is built from (section 2.3: vertices; 2.4.1: internal edges; 2.5: rest positions ``P`` and
``Status``). :func:`paper_scene` is the scene of section 3.

The parts, one module each: :mod:`~dynnet.meshes.primitives` (sphere, box, cylinder),
:mod:`~dynnet.meshes.interior` (interior points), :mod:`~dynnet.meshes.internal_edges` (2.4.1's
rules), :mod:`~dynnet.meshes.fixed` (2.5's fixed regions), :mod:`~dynnet.meshes.assembly`
(:class:`Body`, :func:`assemble`) and :mod:`~dynnet.meshes.paper` (section 3's scene). Every
name is importable from ``dynnet.meshes`` as well.

Node numbering, everywhere: bodies in the order given; inside a body, its surface vertices first
(in mesh vertex order), then its interior points.
"""

from __future__ import annotations

from dynnet.meshes.assembly import Assembly, Body, EdgeRule, assemble
from dynnet.meshes.fixed import FixedSpec as FixedSpec
from dynnet.meshes.fixed import fixed_mask
from dynnet.meshes.interior import _surface_distance as _surface_distance
from dynnet.meshes.interior import interior_grid, interior_random
from dynnet.meshes.internal_edges import (
    edges_from_faces,
    edges_from_tetrahedra,
    edges_within_distance,
    tetrahedra,
)
from dynnet.meshes.paper import (
    PAPER_CUBE_CENTRE,
    PAPER_CUBE_EDGE,
    PAPER_INTERIOR_MARGIN,
    PAPER_INTERIOR_SPACING,
    PAPER_SPHERE_CENTRE,
    PAPER_SPHERE_RADIUS,
    paper_cube,
    paper_scene,
    paper_sphere,
)
from dynnet.meshes.primitives import cylinder, subdivided_box, uv_sphere

__all__ = [
    "Assembly",
    "Body",
    "EdgeRule",
    "PAPER_CUBE_CENTRE",
    "PAPER_CUBE_EDGE",
    "PAPER_INTERIOR_MARGIN",
    "PAPER_INTERIOR_SPACING",
    "PAPER_SPHERE_CENTRE",
    "PAPER_SPHERE_RADIUS",
    "assemble",
    "cylinder",
    "edges_from_faces",
    "edges_from_tetrahedra",
    "edges_within_distance",
    "fixed_mask",
    "interior_grid",
    "interior_random",
    "paper_cube",
    "paper_scene",
    "paper_sphere",
    "subdivided_box",
    "tetrahedra",
    "uv_sphere",
]
