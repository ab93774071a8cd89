"""A scenario written back as TOML (:func:`to_toml`): the writer of the subset of
TOML the scenario files use."""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from typing import Any

__all__ = ["to_toml"]


_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def _key(key: str) -> str:
    return key if _BARE_KEY.match(key) else _string_literal(key)


def _string_literal(s: str) -> str:
    escaped = (s.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")
               .replace("\t", "\\t").replace("\r", "\\r"))  # fmt: skip
    escaped = "".join(c if ord(c) >= 0x20 and ord(c) != 0x7F else f"\\u{ord(c):04x}"
                      for c in escaped)  # fmt: skip
    return f'"{escaped}"'


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return _string_literal(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"cannot write {type(v).__name__} as TOML")


def _is_table_array(v: Any) -> bool:
    return isinstance(v, list) and len(v) > 0 and all(isinstance(x, dict) for x in v)


def to_toml(data: Mapping) -> str:
    """``data`` as TOML text; ``tomllib.loads(to_toml(d)) == d`` for scenario-like data.

    >>> to_toml({"a": 1, "t": {"x": [1.5, 2.0]}, "objs": [{"name": "s"}]})
    'a = 1\\n\\n[t]\\nx = [1.5, 2.0]\\n\\n[[objs]]\\nname = "s"\\n'
    """
    lines: list[str] = []
    _emit(data, [], lines)
    return "\n".join(lines).strip("\n") + "\n"


def _is_flat(v: Any) -> bool:
    return isinstance(v, dict) and not any(
        isinstance(x, dict) or _is_table_array(x) for x in v.values()
    )


def _emit(table: Mapping, prefix: list[str], lines: list[str]) -> None:
    """Key/values first (small tables inside a table inline), then sub-tables."""

    def inline(v: Any) -> bool:
        if _is_table_array(v):
            return False
        return not isinstance(v, dict) or (bool(prefix) and _is_flat(v))

    for k, v in table.items():
        if inline(v):
            lines.append(f"{_key(k)} = {_value(v)}")
    for k, v in table.items():
        if inline(v):
            continue
        header = ".".join(_key(p) for p in (*prefix, k))
        if isinstance(v, dict):
            lines.extend(("", f"[{header}]"))
            _emit(v, [*prefix, k], lines)
        else:
            for item in v:
                lines.extend(("", f"[[{header}]]"))
                _emit(item, [*prefix, k], lines)
