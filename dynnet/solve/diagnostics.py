"""Warnings for setups that are probably wrong: the run goes on, and says what to change.

Each warning is a :class:`SetupWarning` (a ``UserWarning``) issued with :func:`warnings.warn`, so a
library user sees it once and can filter it, and it is recorded in ``RunResult.warnings`` and
``report.json``'s ``warnings`` (``dynnet run`` prints it on stderr too):

* an object with no fixed node and no external input that, held by the contacts alone, moved as
  a rigid body (its mean displacement) by more than it deformed: it slid away;
* objects that do not touch at rest (no vertex in contact, no edge through another's): there is
  nothing to resolve;
* (from the scenario loader) a fixed region that matches no node of its object.

Scenes that cannot be resolved at all are not warned about but refused
(:func:`dynnet.solve.scheduler.refuse_unresolvable`).
"""

from __future__ import annotations

import warnings

import numpy as np

from dynnet.contact.edges import EdgeContact

__all__ = ["SetupWarning", "after_run", "before_run", "warn"]


class SetupWarning(UserWarning):
    """A setup that is probably wrong (the run goes on)."""


def warn(message: str, collected: list[str] | None = None) -> None:
    """Issue ``message`` as a :class:`SetupWarning` and append it to ``collected``."""
    if collected is not None:
        collected.append(message)
    warnings.warn(message, SetupWarning, stacklevel=3)


def unheld_objects(network) -> list[int]:
    """Objects with no fixed node and no external input on any node."""
    held = np.zeros(network.n_objects, dtype=bool)
    np.logical_or.at(held, network.object_index, network.status == 0)
    pushed = np.zeros(network.n_objects, dtype=bool)
    external = np.any(np.asarray(network.external_input) != 0, axis=1)
    np.logical_or.at(pushed, network.object_index, external)
    return [b for b in range(network.n_objects) if not held[b] and not pushed[b]]


def edges_cross_at_rest(network) -> bool:
    """Whether a surface edge of one object passes through another's at the rest positions (an
    edge-edge row of :mod:`dynnet.contact.edges` with a gap below 0): objects can overlap with no
    vertex in contact, an edge across another's edge."""
    faces = network.topology.faces
    if faces is None or not len(faces):
        return False
    rule = EdgeContact(faces, network.topology.face_object)
    return rule.crossing(network.rest_positions, network.mean_edge_length())


def before_run(network, correspondences) -> list[str]:
    """The warnings a network and its rest-state correspondences call for, issued."""
    found: list[str] = list(getattr(network, "setup_warnings", []))  # the scenario's, issued
    if network.n_objects > 1 and not len(correspondences) and not edges_cross_at_rest(network):
        warn(
            "the objects do not touch at rest (no vertex in contact with another object): there "
            "is nothing to resolve; move them so that they overlap",
            found,
        )
    return found


def after_run(network, positions: np.ndarray) -> list[str]:
    """After a run: every object held by nothing but the contacts whose rigid motion (its mean
    displacement) is larger than both its deformation and a tenth of the mean edge length."""
    found: list[str] = []
    displacement = np.asarray(positions) - network.rest_positions
    for b in unheld_objects(network):
        own = displacement[network.object_index == b]
        mean = own.mean(axis=0)
        deformed = float(np.linalg.norm(own - mean, axis=1).max(initial=0.0))
        moved = float(np.linalg.norm(mean))
        if moved > max(deformed, 0.1 * network.mean_edge_length()):
            x, y, z = (float(c) for c in mean)
            warn(
                f"object {network.names[b]!r} has no fixed node and no external input: held by "
                f"the contacts alone, it moved as a rigid body by ({x:.3g}, {y:.3g}, {z:.3g}) "
                f"(its mean displacement), more than it deformed (at most {deformed:.3g}): it "
                "slid away; fix part of it (fixed = ...) away from the contact",
                found,
            )
    return found
