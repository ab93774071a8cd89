"""Memory estimates made before building, so that an input too large fails at once, clearly.

A network holds one Python object per node and per directed edge on a networkx graph (sections
2.3-2.5), so its size is linear in the nodes and edges; the constants below were measured with
:mod:`tracemalloc` (about 1.5 kB per node, 1.0 kB per undirected internal edge, 0.5 kB per
materialised external edge) and rounded up. :func:`require_memory` compares an estimate with the
memory available: ``MemAvailable`` of ``/proc/meminfo``, else the free physical pages, or the
environment variable ``DYNNET_MEMORY_LIMIT`` (bytes, or with a suffix k, M, G) when it is set.

>>> network_bytes(nodes=3236, internal_edges=20000) < 40 * 2**20
True
>>> with memory_limit("1M"):
...     require_memory(network_bytes(10_000, 50_000), "the network", "use coarser meshes")
Traceback (most recent call last):
...
dynnet.errors.ResourceError: the network would need about 80.6 MB, more than the 1.0 MB ...
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterator
from contextlib import contextmanager

from dynnet.errors import InputError, ResourceError

__all__ = [
    "BYTES_PER_EXTERNAL_EDGE",
    "BYTES_PER_INTERNAL_EDGE",
    "BYTES_PER_NODE",
    "available_memory",
    "mesh_bytes",
    "memory_limit",
    "network_bytes",
    "require_memory",
]

#: a Node, its graph entry and its arrays (measured 1.5 kB)
BYTES_PER_NODE = 2048
#: an undirected internal edge: two InternalEdge objects and their graph entries (measured 1.0 kB)
BYTES_PER_INTERNAL_EDGE = 1280
#: one materialised ExternalEdge and its graph entry (measured 0.48 kB)
BYTES_PER_EXTERNAL_EDGE = 640
#: the environment variable that overrides the available memory
LIMIT_VARIABLE = "DYNNET_MEMORY_LIMIT"
_SUFFIX = {"": 1, "k": 2**10, "m": 2**20, "g": 2**30, "t": 2**40}


#: a mesh vertex or face while a primitive is built (its arrays and the temporaries)
BYTES_PER_MESH_ELEMENT = 160


def mesh_bytes(vertices: int, faces: int) -> int:
    """Estimated peak bytes of building a mesh with these counts."""
    return BYTES_PER_MESH_ELEMENT * (int(vertices) + int(faces))


def network_bytes(nodes: int, internal_edges: int, external_edges: int = 0) -> int:
    """Estimated bytes of a network with these counts (``external_edges``: materialised ones)."""
    return (BYTES_PER_NODE * int(nodes) + BYTES_PER_INTERNAL_EDGE * int(internal_edges)
            + BYTES_PER_EXTERNAL_EDGE * int(external_edges))  # fmt: skip


def _parse_limit(text: str) -> int:
    match = re.fullmatch(r"\s*(\d+(?:\.\d*)?)\s*([kKmMgGtT]?)i?[bB]?\s*", text)
    if match is None:
        raise InputError(f"{LIMIT_VARIABLE} = {text!r}: must be a number of bytes, optionally "
                         "with a suffix k, M, G or T (e.g. 512M)")  # fmt: skip
    return int(float(match.group(1)) * _SUFFIX[match.group(2).lower()])


def available_memory() -> tuple[int | None, str]:
    """The bytes that may be used and where that figure comes from (None: unknown)."""
    override = os.environ.get(LIMIT_VARIABLE)
    if override is not None:
        return _parse_limit(override), LIMIT_VARIABLE
    try:
        with open("/proc/meminfo", encoding="ascii") as meminfo:
            for line in meminfo:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024, "MemAvailable in /proc/meminfo"
    except OSError:
        pass
    try:
        pages = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        return int(pages), "free physical memory"
    except (AttributeError, OSError, ValueError):
        return None, "unknown"


@contextmanager
def memory_limit(limit: str | int) -> Iterator[None]:
    """Within the block, take ``limit`` (bytes, or text such as ``"512M"``) as the available
    memory (sets :data:`LIMIT_VARIABLE`, restored afterwards)."""
    _parse_limit(str(limit))
    before = os.environ.get(LIMIT_VARIABLE)
    os.environ[LIMIT_VARIABLE] = str(limit)
    try:
        yield
    finally:
        if before is None:
            del os.environ[LIMIT_VARIABLE]
        else:
            os.environ[LIMIT_VARIABLE] = before


def _size(n: float) -> str:
    for unit in ("B", "kB", "MB", "GB"):
        if n < 1024 or unit == "GB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{int(n)} B"
        n /= 1024
    return f"{n:.1f} TB"  # pragma: no cover


def require_memory(needed: int, what: str, suggestion: str) -> None:
    """Raise :class:`~dynnet.errors.ResourceError` when ``needed`` bytes exceed what is
    available; the message names ``what``, both figures and ``suggestion``."""
    limit, source = available_memory()
    if limit is not None and needed > limit:
        raise ResourceError(f"{what} would need about {_size(needed)}, more than the "
                            f"{_size(limit)} available ({source}); {suggestion}")  # fmt: skip
