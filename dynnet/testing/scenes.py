"""Small penetrating scenes for property tests: fixed examples and hypothesis strategies.

Every scene is a list of :class:`dynnet.meshes.Body` (surface meshes, ``"faces"`` edges, no
interior points) small enough to run in a fraction of a second: a few hundred nodes at most.
Build a network with ``DynamicNetwork.from_meshes(bodies)``.

>>> from dynnet import DynamicNetwork
>>> net = DynamicNetwork.from_meshes(two_boxes())
>>> net.n_nodes, net.names
(112, ('lower', 'upper'))
"""

from __future__ import annotations

import numpy as np
import trimesh
from hypothesis import strategies as st

from dynnet.material import Material
from dynnet.meshes import Body, subdivided_box, uv_sphere
from dynnet.testing.shapes import rotations

__all__ = [
    "meshes",
    "penetrating_scenes",
    "sphere_into_box",
    "three_objects",
    "two_boxes",
]


def _lowest(body_mesh: trimesh.Trimesh) -> float:
    return float(np.asarray(body_mesh.vertices)[:, 2].min())


def two_boxes(
    overlap: float = 0.2,
    offset: tuple[float, float] = (0.1, 0.05),
    divisions: int = 3,
    k: tuple[float, float] = (1.0, 2.0),
    h: tuple[float, float] = (0.0, 0.0),
) -> list[Body]:
    """Two unit cubes, the upper one pushed ``overlap`` into the lower one and shifted sideways
    by ``offset`` (so the grids do not match). The lower cube is held below ``z <= -0.4``, the
    upper one above ``z >= 1.4 - overlap``; ``6 d^2 + 2`` nodes each (56 for ``d = 3``).

    >>> [b.n_nodes for b in two_boxes()], two_boxes()[1].fixed
    ([56, 56], 'z >= 1.2')
    """
    mesh = subdivided_box(1.0, divisions)
    top = 1.0 - overlap
    return [
        Body("lower", mesh, Material(k[0], h[0]), fixed="z <= -0.4"),
        Body("upper", mesh, Material(k[1], h[1]), fixed=f"z >= {top + 0.4:.12g}",
             translation=(offset[0], offset[1], top)),
    ]  # fmt: skip


def sphere_into_box(
    radius: float = 0.5,
    depth: float = 0.15,
    segments: int = 12,
    rings: int = 7,
    divisions: int = 4,
    k: tuple[float, float] = (3.0, 1.0),
    rigid_sphere: bool = False,
) -> list[Body]:
    """A UV sphere pushed ``depth`` into the top face of a box (edge 1.5), as in the paper's
    scene at a small scale. The box is held below its lower half, the sphere above its centre
    (or entirely, ``rigid_sphere``).

    >>> s, b = sphere_into_box()
    >>> s.n_nodes, b.n_nodes, s.fixed
    (86, 98, 'z >= 1.1')
    """
    sphere = uv_sphere(radius, segments, rings)
    edge = 1.5
    cz = edge / 2 + radius - depth
    return [
        Body("sphere", sphere, Material(k[0]), fixed="all" if rigid_sphere else f"z >= {cz:.12g}",
             translation=(0.0, 0.0, cz)),
        Body("box", subdivided_box(edge, divisions), Material(k[1]), fixed="z <= 0"),
    ]  # fmt: skip


def three_objects(depth: float = 0.12) -> list[Body]:
    """A slab (held at its bottom) with a sphere and a small box pressed into its top, side by
    side: two contacts, three objects.

    >>> [b.name for b in three_objects()], sum(b.n_nodes for b in three_objects())
    (['slab', 'sphere', 'block'], 216)
    """
    slab = trimesh.Trimesh(
        subdivided_box(1.0, 4).vertices * np.array([2.4, 1.2, 0.5]), subdivided_box(1.0, 4).faces,
        process=False,
    )  # fmt: skip
    r = 0.4
    sphere_z = 0.25 + r - depth
    block_z = 0.25 + 0.3 - depth
    return [
        Body("slab", slab, Material(1.0), fixed="z <= -0.2"),
        Body("sphere", uv_sphere(r, 10, 6), Material(2.0, 0.2), fixed=f"z >= {sphere_z:.12g}",
             translation=(-0.6, 0.0, sphere_z)),
        Body("block", subdivided_box(0.6, 3), Material(0.7, -0.1),
             fixed=f"z >= {block_z + 0.2:.12g}", translation=(0.6, 0.05, block_z)),
    ]  # fmt: skip


# ------------------------------------------------------------------------------------------------
# hypothesis strategies


def _closed_mesh(draw, size: float, max_divisions: int, max_segments: int) -> trimesh.Trimesh:
    if draw(st.booleans()):
        return subdivided_box(size, draw(st.integers(1, max_divisions)))
    segments = draw(st.integers(4, max_segments))
    rings = draw(st.integers(2, max(2, max_segments - 2)))
    return uv_sphere(size / 2, segments, rings)


@st.composite
def meshes(draw, max_divisions: int = 4, max_segments: int = 12) -> trimesh.Trimesh:
    """Random closed meshes: boxes or UV spheres of random resolution, randomly scaled (per
    axis, positive), rotated and translated. Watertight, outward, at most a few hundred vertices.
    """
    mesh = _closed_mesh(draw, draw(st.floats(0.2, 3.0)), max_divisions, max_segments)
    scale = np.array([draw(st.floats(0.5, 2.0)) for _ in range(3)])
    shift = np.array([draw(st.floats(-5.0, 5.0)) for _ in range(3)])
    v = (np.asarray(mesh.vertices) * scale) @ draw(rotations()).T + shift
    return trimesh.Trimesh(v, np.asarray(mesh.faces), process=False)


@st.composite
def penetrating_scenes(draw, max_objects: int = 3, rigid: bool = True) -> list[Body]:
    """Random penetrating scenes: a base box held at its bottom and one or two bodies (boxes or
    spheres of random size and resolution) pushed into its top face, shifted sideways.

    Materials ``k`` in [0.5, 5], ``h`` in [-0.3, 0.45]; each pressing body is held on its upper
    part (a random fraction), or entirely (rigid) when ``rigid`` allows. The penetration is
    between 5 % and 25 % of the pressing body's height. At most ~250 nodes.
    """

    def material():
        return Material(draw(st.floats(0.5, 5.0)), draw(st.floats(-0.3, 0.45)))

    n_press = draw(st.integers(1, max(1, max_objects - 1)))
    width = 1.0 + 0.8 * n_press
    base_h = draw(st.floats(0.4, 1.0))
    base = subdivided_box(1.0, draw(st.integers(2, 4)))
    base = trimesh.Trimesh(np.asarray(base.vertices) * np.array([width, 1.2, base_h]),
                           np.asarray(base.faces), process=False)  # fmt: skip
    held = draw(st.floats(0.1, 0.45))
    bodies = [Body("base", base, material(), fixed=f"z <= {-base_h / 2 + held * base_h:.12g}")]
    slot = width / n_press
    for i in range(n_press):
        size = draw(st.floats(0.3, 0.8)) * min(slot, 1.0)
        mesh = _closed_mesh(draw, size, 3, 10)
        height = float(np.ptp(np.asarray(mesh.vertices)[:, 2]))
        depth = draw(st.floats(0.05, 0.25)) * height
        cx = -width / 2 + slot * (i + 0.5) + draw(st.floats(-0.15, 0.15)) * slot
        cy = draw(st.floats(-0.1, 0.1))
        cz = base_h / 2 - _lowest(mesh) - depth
        if rigid and draw(st.integers(0, 4)) == 0:
            fixed = "all"
        else:
            frac = draw(st.floats(0.3, 0.7))  # share of the height left mobile
            fixed = f"z >= {cz + _lowest(mesh) + frac * height:.12g}"
        bodies.append(Body(f"body{i + 1}", mesh, material(), fixed=fixed,
                           translation=(cx, cy, cz)))  # fmt: skip
    return bodies
