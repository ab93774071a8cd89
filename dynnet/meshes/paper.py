"""The paper's scene (section 3; shared/notes/paper-findings.md "The paper's scene, exactly"):
its constants, its sphere and cube, and the two-body scene."""

from __future__ import annotations

import trimesh

from dynnet.errors import require
from dynnet.material import Material
from dynnet.meshes.assembly import Body, EdgeRule, _check_edge_rule
from dynnet.meshes.interior import interior_grid
from dynnet.meshes.primitives import subdivided_box, uv_sphere

PAPER_SPHERE_RADIUS = 45.0
PAPER_CUBE_EDGE = 90.0
#: Cube centre: its bottom face is the plane z = 0.
PAPER_CUBE_CENTRE = (0.0, 0.0, 45.0)
#: Sphere centre: the top of the sphere reaches z = 15.3, 17 % of its diameter into the cube.
PAPER_SPHERE_CENTRE = (0.0, 0.0, -29.7)
#: Spacing of the interior grids (an eighth of the cube's edge).
PAPER_INTERIOR_SPACING = 11.25
#: Interior points closer than this to the surface are dropped. Any margin in (4.81, 5.625]
#: gives the reported 160 sphere / 512 cube points (the cube's outer grid layer lies 5.625 from
#: its faces, the sphere's shell of 48 points at radius 40.17 lies 4.81 from its facets, the
#: next shell inward 7.93); 0.45 * spacing = 5.0625 sits inside that window, away from both ends.
PAPER_INTERIOR_MARGIN = 0.45 * PAPER_INTERIOR_SPACING


def paper_sphere(radius: float = PAPER_SPHERE_RADIUS) -> trimesh.Trimesh:
    """The sphere of section 3: 1026 vertices, 2048 triangles (32 segments x 33 bands).

    Examples
    --------
    >>> m = paper_sphere()
    >>> len(m.vertices), len(m.faces)
    (1026, 2048)
    """
    return uv_sphere(radius, segments=32, rings=32)


def paper_cube(edge: float = PAPER_CUBE_EDGE) -> trimesh.Trimesh:
    """The cube of section 3: 1538 vertices, 3072 triangles, each face 16 x 16 (spacing 5.625).

    Examples
    --------
    >>> m = paper_cube()
    >>> len(m.vertices), len(m.faces)
    (1538, 3072)
    """
    return subdivided_box(edge, divisions=16)


def paper_scene(
    rigid_sphere: bool = False,
    interior: bool = True,
    edge_rule: EdgeRule = "tetrahedra",
    k_sphere: float = 3.0,
    k_cube: float = 1.0,
    h: float = 0.0,
) -> list[Body]:
    """The scene of section 3: a sphere (r = 45) pushed 15.3 units into a cube (edge 90).

    The cube is centred at :data:`PAPER_CUBE_CENTRE` (bottom face z = 0), the sphere at
    :data:`PAPER_SPHERE_CENTRE`, so it penetrates 17 % of its diameter. Fixed ("held by two
    hands"): the cube's upper half ``z >= 45`` and the sphere's lower half ``z <= -29.7``, or the
    whole sphere when ``rigid_sphere`` (Figure 7). Interior points: a grid of spacing 11.25 offset
    by half a spacing from each body's centre, at least :data:`PAPER_INTERIOR_MARGIN` from the
    surface (160 in the sphere, 512 in the cube).

    Parameters
    ----------
    rigid_sphere : bool
        Fix every sphere node (Figure 7).
    interior : bool
        Add the interior grids.
    edge_rule : "tetrahedra", "faces" or ("distance", threshold)
        Stored on both bodies (used by :func:`assemble` unless it is given a rule); "faces"
        requires ``interior=False``.
    k_sphere, k_cube, h : float
        Materials (Figure 6: ``k_sphere / k_cube = 3``, ``h = 0``).

    Returns
    -------
    list of Body
        ``[sphere, cube]``.

    Examples
    --------
    >>> sphere, cube = paper_scene(interior=False, edge_rule="faces")
    >>> sphere.n_nodes, cube.n_nodes, sphere.fixed, cube.fixed
    (1026, 1538, 'z <= -29.7', 'z >= 45.0')
    """
    rule = _check_edge_rule(edge_rule)
    require(isinstance(rigid_sphere, bool), "rigid_sphere", rigid_sphere, "must be a bool")
    require(isinstance(interior, bool), "interior", interior, "must be a bool")
    require(not (interior and rule == "faces"), "edge_rule", edge_rule,
            "'faces' leaves interior points unconnected: pass interior=False")  # fmt: skip
    sphere_mesh, cube_mesh = paper_sphere(), paper_cube()
    s_in = c_in = None
    if interior:
        half = (PAPER_INTERIOR_SPACING / 2.0,) * 3
        placed_s = sphere_mesh.copy()
        placed_s.apply_translation(PAPER_SPHERE_CENTRE)
        placed_c = cube_mesh.copy()
        placed_c.apply_translation(PAPER_CUBE_CENTRE)
        s_in = interior_grid(placed_s, PAPER_INTERIOR_SPACING, half, PAPER_INTERIOR_MARGIN)
        c_in = interior_grid(placed_c, PAPER_INTERIOR_SPACING, half, PAPER_INTERIOR_MARGIN)
    sphere = Body(
        "sphere",
        sphere_mesh,
        Material(k_sphere, h),
        fixed="all" if rigid_sphere else f"z <= {PAPER_SPHERE_CENTRE[2]}",
        interior=s_in,
        translation=PAPER_SPHERE_CENTRE,
        edge_rule=rule,
    )
    cube = Body(
        "cube",
        cube_mesh,
        Material(k_cube, h),
        fixed=f"z >= {PAPER_CUBE_CENTRE[2]}",
        interior=c_in,
        translation=PAPER_CUBE_CENTRE,
        edge_rule=rule,
    )
    return [sphere, cube]
