"""The errors dynnet raises on bad input.

Every error names what was wrong (the argument or field), the value given and the rule it broke.
They subclass the built-in exception a caller would expect (``ValueError``/``TypeError``), so code
that catches those keeps working.
"""

from __future__ import annotations


class DynnetError(Exception):
    """Base class of every error dynnet raises on purpose."""


class InputError(DynnetError, ValueError):
    """An argument, field or file does not satisfy a documented rule."""


class DetectorError(DynnetError, ValueError):
    """A collision detector returned something that is not a valid Cv (section 2.2)."""


class InputTypeError(InputError, TypeError):
    """An argument of the wrong kind (not a network, not callable, not a Material, ...).

    It is an :class:`InputError` and a :class:`TypeError`, so either ``except`` catches it.
    """


class MeshError(InputError):
    """A surface mesh is damaged: not closed, not manifold, degenerate, inverted or not finite
    (see :mod:`dynnet.mesh_checks`, which also repairs meshes)."""


class ResourceError(InputError):
    """The input would need more memory than is available (see :mod:`dynnet.limits`)."""


def require(condition: bool, name: str, value: object, rule: str) -> None:
    """Raise :class:`InputError` naming ``name``, ``value`` and ``rule`` unless ``condition``.

    >>> require(True, "k", 1.0, "k must be > 0")
    >>> require(False, "k", -1.0, "k must be finite and > 0")
    Traceback (most recent call last):
    ...
    dynnet.errors.InputError: k = -1.0: k must be finite and > 0
    """
    if not condition:
        raise InputError(f"{name} = {value!r}: {rule}")
