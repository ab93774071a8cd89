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
