"""The checks of a scenario file's values: each names the key, the value and the
rule, with a suggestion for a mistyped key (docs/errors.md)."""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Mapping

from dynnet.errors import InputError

__all__ = []


_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


def _fail(path: str, value: object, rule: str) -> InputError:
    return InputError(f"{path} = {value!r}: {rule}")


def _suggest(word: str, choices) -> str:
    close = difflib.get_close_matches(str(word), list(choices), n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else ""


def _check_keys(table: Mapping, allowed, path: str) -> None:
    for key in table:
        if key not in allowed:
            where = f"{path}.{key}" if path else key
            raise InputError(
                f"{where}: unknown key {key!r}{_suggest(key, allowed)} "
                f"(allowed: {', '.join(allowed)})"
            )


def _table(value: object, path: str) -> dict:
    if not isinstance(value, dict):
        raise _fail(path, value, "must be a table")
    return value


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _number(value: object, path: str, *, positive: bool = False, minimum: float | None = None):
    if not _is_number(value) or not math.isfinite(value):
        raise _fail(path, value, "must be a finite number")
    if positive and not value > 0:
        raise _fail(path, value, "must be > 0")
    if minimum is not None and value < minimum:
        raise _fail(path, value, f"must be >= {minimum}")
    return float(value)


def _integer(value: object, path: str, minimum: int) -> int:
    if not isinstance(value, int) or isinstance(value, bool) or value < minimum:
        raise _fail(path, value, f"must be an integer >= {minimum}")
    return value


def _vector(value: object, path: str) -> tuple[float, float, float]:
    if not isinstance(value, list) or len(value) != 3:
        raise _fail(path, value, "must be a list of 3 finite numbers")
    return tuple(_number(x, f"{path}[{i}]") for i, x in enumerate(value))  # type: ignore


def _string(value: object, path: str) -> str:
    if not isinstance(value, str):
        raise _fail(path, value, "must be a string")
    return value


def _nonzero_vector(value: object, path: str, what: str) -> tuple[float, float, float]:
    """A list of 3 finite numbers, not all 0, scaled to unit length."""
    vector = _vector(value, path)
    norm = math.sqrt(sum(x * x for x in vector))
    if not norm > 0 or not math.isfinite(norm):
        raise _fail(path, value, f"must be non-zero ({what})")
    return tuple(x / norm for x in vector)  # type: ignore[return-value]
