"""Held contact normals: a contact that keeps its face keeps its direction (the direct solver).

The detector gives each contact vertex the other surface's *smoothed* normal at its closest point
(:mod:`dynnet.collision.surface`): the face's normal in its interior, turning to the edge's or
corner's pseudo-normal near the face's border. Where it turns steeply (a sharp edge of the other
body), a vertex pushed along one direction moves its closest point to where the normal is the
other, and back: the contact direction flips every round or outer iteration while everything
stays outside (measured: ``cylinder-across-edge@3x`` on the direct solver stalled at 330 eps2,
one vertex's normal on the same face alternating 17.7 degrees each iteration;
``block-edge-into-face@3x`` on the rounds, ``cylinder-across-edge@2x`` on the direct solver
likewise).

The rule (hysteresis on the direction where it turns): a contact row whose vertex had a row on
the *same face* last round, with a force, keeps last round's normal while the detector's new one
is within :data:`HOLD_ANGLE` of it and one of the two is a turned one (off the face's own normal
by more than :data:`TURNED_ANGLE`: the closest point near the face's border); its gap is
measured along the held normal, ``g = n_held . (x - c)`` with ``c`` the closest point (the
weights are the detector's). Otherwise (another face, no force, a larger turn, or both normals
the face's: a contact inside a face follows the face as it tilts) the detector's normal is taken,
so a contact inside a face ends along the face's normal exactly as before.

Where it applies: the direct solver's outer iterations
(:func:`dynnet.solve.direct.solve_equilibrium`), whose normals are the points each linearisation
is taken at, once they stalled without it (its held-normal stage; final
numbers in benchmarks/README.md, session 5). Measured with it from the first iteration on seven
scenes (``cylinder-across-edge`` at 2x and 3x, ``sphere-into-edge`` at 2x and 3x,
``block-edge-into-face@3x``, ``box-corner-into-sphere@3x``, ``paper``): all converge, in 11, 70,
33, 31, 47, 11 and 8 outer iterations; without it both ``cylinder-across-edge`` levels stall and
the others take 89, 278, 83 and 63 (``paper`` 8); but ``block-edge-into-face@2x``, solved in 31
without it, stalled with it, hence only after a stall. The rounds do not use it: their contacts
move a little every round and their normals must follow the faces (measured with it: converged,
but ``cylinder-across-edge@2x`` in 466 rounds instead of 134, ``@3x`` in 344 instead of 194,
``sphere-into-edge@3x`` in 195 instead of 101, with the edge-edge rows on from the first
round).

Why it terminates where the flip did not: a held row is a fixed plane, the case the projected
force update settles on (a flat face); a normal changes only by a jump of more than
:data:`HOLD_ANGLE`, which a period-2 flip of a smaller amplitude never makes. Why it stays right:
for any unit ``n``, ``n . (x - c) <= |x - c|``, the distance to the closest point, so a vertex held
at a gap >= margin along a held normal is at least that far from the other surface (the
non-penetration the certificate checks is never traded away); what the held normal changes is
only the direction of the contact force, by less than :data:`HOLD_ANGLE`.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from dynnet.collision.base import Correspondences

#: A row keeps last round's normal while the detector's differs from it by less than this
#: (degrees): above the flips measured (9-18 degrees between two directions, see the module doc),
#: well below a sharp edge's turn (45 degrees across a cube's edge).
HOLD_ANGLE = 25.0

#: A normal counts as turned (its closest point in the smoothing zone near the face's border)
#: when it is off the face's own normal by more than this (degrees).
TURNED_ANGLE = 1.0


def hold_normals(
    found: Correspondences,
    previous: Correspondences | None,
    forces: np.ndarray | None,
    positions: np.ndarray,
    angle: float = HOLD_ANGLE,
) -> Correspondences:
    """``found`` with the normal (and the gap along it) of every row that the rule holds taken
    from ``previous`` (last round's rows, with their ``forces``), at ``positions``."""
    import os

    if os.environ.get("HOLD_NORMALS") == "0":
        return found
    if (not len(found) or previous is None or forces is None or not len(previous)
            or not found.on_surface or not previous.on_surface):  # fmt: skip
        return found
    forces = np.asarray(forces, dtype=float)
    row = np.minimum(np.searchsorted(previous.vertices, found.vertices), len(previous) - 1)
    old = previous.normals[row]
    held = (
        (previous.vertices[row] == found.vertices)
        & (previous.faces[row] == found.faces)
        & (forces[row] > 0)
        & (np.einsum("ij,ij->i", old, found.normals) > np.cos(np.radians(angle)))
    )
    if not held.any():
        return found
    targets, weights = found.targets.reshape(-1, 3), found.weights.reshape(-1, 3)
    positions = np.asarray(positions, dtype=float)
    a, b, c = (positions[targets[:, k]] for k in range(3))
    face = np.cross(b - a, c - a)
    face /= np.maximum(np.linalg.norm(face, axis=1), 1e-300)[:, None]
    straight = np.cos(np.radians(TURNED_ANGLE))
    turned = (np.abs(np.einsum("ij,ij->i", face, old)) < straight) | (
        np.abs(np.einsum("ij,ij->i", face, found.normals)) < straight
    )
    held &= turned
    if not held.any():
        return found
    normals = np.where(held[:, None], old, found.normals)
    closest = np.einsum("cj,cja->ca", weights, positions[targets])
    gaps = np.where(held, np.einsum("ij,ij->i", normals, positions[found.vertices] - closest),
                    found.gaps)  # fmt: skip
    return dataclasses.replace(found, normals=normals, gaps=gaps)
