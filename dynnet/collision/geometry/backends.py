"""The optional accelerated libraries (libigl, embreex), imported lazily, and the inside-test
backends usable here."""

from __future__ import annotations

import functools
import os

#: Threads libigl uses unless ``IGL_NUM_THREADS`` is already set. Its thread pool costs more than
#: it saves on meshes of a few thousand faces: on the paper's scene (2 cores) the fast winding
#: number took 2.7 ms with one thread and 4.0 ms with two (7.0 ms when other work shares the CPU).
IGL_THREADS = "1"


@functools.cache
def _import_igl():
    """The ``igl`` module, or None. Sets ``IGL_NUM_THREADS`` (see :data:`IGL_THREADS`) if unset."""
    os.environ.setdefault("IGL_NUM_THREADS", IGL_THREADS)
    try:
        import igl
    except ImportError:  # pragma: no cover - depends on the environment
        return None
    return igl


@functools.cache
def _igl_fast_winding():
    """libigl's triangle-soup fast winding number, or None.

    libigl >= 2.6 (nanobind) calls it ``fast_winding_number(V, F, Q)`` (overloaded with the
    point-cloud version); 2.2 - 2.5 (pybind11) called it ``fast_winding_number_for_meshes``.
    """
    igl = _import_igl()
    if igl is None:  # pragma: no cover - depends on the environment
        return None
    function = getattr(igl, "fast_winding_number_for_meshes", None)
    if function is None:
        function = getattr(igl, "fast_winding_number", None)
    return function


@functools.cache
def _igl_point_mesh_distance():
    """libigl's ``point_mesh_squared_distance(P, V, F) -> (sqrD, I, C)``, or None."""
    igl = _import_igl()
    if igl is None:  # pragma: no cover - depends on the environment
        return None
    return getattr(igl, "point_mesh_squared_distance", None)


@functools.cache
def _has_embree() -> bool:
    try:
        import embreex  # noqa: F401
        import trimesh  # noqa: F401
    except ImportError:  # pragma: no cover - depends on the environment
        return False
    return True


def available_backends() -> tuple[str, ...]:
    """The :func:`inside` backends usable here, best first (``"crossings"``, ``"numpy"`` always).

    >>> available_backends()[0], available_backends()[-1]
    ('crossings', 'numpy')
    """
    found = ["crossings"]
    if _igl_fast_winding() is not None:
        found.append("igl")
    if _has_embree():
        found.append("embree")
    found.append("numpy")
    return tuple(found)
