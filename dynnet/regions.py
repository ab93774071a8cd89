"""Fixed regions (section 2.5, ``Status``): the grammar of a region spec, checked without numpy.

A spec is ``"all"``, ``"none"``, a half-space ``"<axis> <op> <number>"`` (axis x, y or z, op one
of ``< <= > >=``), a list of half-spaces, a boolean mask or an array of node indices. Half-spaces
are parsed with a regular expression, never evaluated. :func:`dynnet.meshes.fixed_mask` turns a
spec into the mask of the points it fixes; the scenario loader checks a spec with
:func:`check_spec` while it reads the file, before any mesh is built (or numpy imported).

>>> parse_half_space("z >= 45")
(2, '>=', 45.0)
>>> check_spec("__import__('os')")
Traceback (most recent call last):
...
dynnet.errors.InputError: fixed = "__import__('os')": not a valid fixed region; accepted: ...
"""

from __future__ import annotations

import math
import re

from dynnet.errors import InputError, require

__all__ = ["ACCEPTED", "HALF_SPACE", "check_spec", "parse_half_space"]

_NUMBER = r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?"
#: a half-space: axis, comparison, bound
HALF_SPACE = re.compile(rf"^\s*([xyz])\s*(<=|>=|<|>)\s*({_NUMBER})\s*$")
#: the accepted forms, as error messages name them
ACCEPTED = (
    '"all", "none", a half-space "x|y|z <|<=|>|>= number" (e.g. "z >= 45"), a list of '
    "half-space strings (their union), a boolean mask of shape (n,), or an array of node indices"
)


def parse_half_space(spec: str) -> tuple[int, str, float]:
    """``(axis 0-2, comparison, bound)`` of a half-space spec, else an InputError."""
    match = HALF_SPACE.match(spec)
    if match is None:
        raise InputError(f"fixed = {spec!r}: not a valid fixed region; accepted: {ACCEPTED}")
    axis, op, number = match.groups()
    value = float(number)
    require(math.isfinite(value), "fixed", spec, "the half-space bound must be finite")
    return "xyz".index(axis), op, value


def check_spec(spec: object) -> None:
    """Validate the parts of a spec that do not depend on the number of points."""
    if isinstance(spec, str):
        if spec.strip().lower() not in ("all", "none"):
            parse_half_space(spec)
    elif isinstance(spec, (list, tuple)) and spec and all(isinstance(s, str) for s in spec):
        for s in spec:
            parse_half_space(s)
