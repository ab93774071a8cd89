"""dynnet: dynamic networks for the deformation of penetrating 3D objects.

A reference implementation of E. Arbabi, "Dynamic Network: Graphical Deformation of Penetrated
Objects". See docs/formalism.md for the map from the paper's sections to this package.

The public names below are imported when first used (PEP 562), so that ``import dynnet`` and the
``dynnet`` command's start (``dynnet --help``) do not pay for numpy, scipy and networkx;
``from dynnet import run``, ``dynnet.run`` and ``dir(dynnet)`` work as with plain imports, and so
does a submodule reached as an attribute (``dynnet.meshes``).
"""

from __future__ import annotations

import importlib
import sys
import types
from typing import TYPE_CHECKING

__version__ = "0.1.0"

__all__ = [
    "ConstantStep", "Correspondences", "Detector", "DetectorError", "DynamicNetwork",
    "DynnetError", "Explanation", "ExternalEdge", "FunctionDetector", "GammaBetaStep", "InputError",
    "InternalEdge", "Material", "NeighbourState", "Node", "RoundRecord", "RunResult",
    "Scheduler", "Topology", "Trace", "explain", "run", "show",
]  # fmt: skip

#: the module that defines each name of ``__all__``
_HOMES = {
    "dynnet.collision.base": ("Correspondences", "Detector", "FunctionDetector", "Topology"),
    "dynnet.edges": ("ExternalEdge", "InternalEdge"),
    "dynnet.errors": ("DetectorError", "DynnetError", "InputError"),
    "dynnet.explain": ("Explanation", "explain"),
    "dynnet.material": ("Material",),
    "dynnet.network": ("DynamicNetwork",),
    "dynnet.notebook": ("show",),
    "dynnet.nodes": ("NeighbourState", "Node"),
    "dynnet.records": ("RoundRecord", "RunResult"),
    "dynnet.runner": ("run",),
    "dynnet.scheduler": ("ConstantStep", "GammaBetaStep", "Scheduler"),
    "dynnet.trace": ("Trace",),
}  # fmt: skip
_HOME = {name: module for module, names in _HOMES.items() for name in names}

if TYPE_CHECKING:  # the same names as plain imports, for type checkers and static readers
    from dynnet.collision.base import Correspondences, Detector, FunctionDetector, Topology
    from dynnet.edges import ExternalEdge, InternalEdge
    from dynnet.errors import DetectorError, DynnetError, InputError
    from dynnet.explain import Explanation, explain
    from dynnet.material import Material
    from dynnet.network import DynamicNetwork
    from dynnet.nodes import NeighbourState, Node
    from dynnet.notebook import show
    from dynnet.records import RoundRecord, RunResult
    from dynnet.runner import run
    from dynnet.scheduler import ConstantStep, GammaBetaStep, Scheduler
    from dynnet.trace import Trace


def __getattr__(name: str):
    """A public name, imported from its module on first use (then kept here), or a submodule."""
    home = _HOME.get(name)
    if home is not None:
        value = getattr(importlib.import_module(home), name)
        globals()[name] = value
        return value
    if not name.startswith("_"):
        try:
            return importlib.import_module(f"{__name__}.{name}")
        except ModuleNotFoundError as error:
            if error.name != f"{__name__}.{name}":  # the submodule exists; something it needs not
                raise
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})


class _Package(types.ModuleType):
    """The package's module type: a submodule bound as an attribute once it is imported never
    hides the public name it shares (``dynnet.explain`` is the function of
    :mod:`dynnet.explain`, as a plain ``from dynnet.explain import explain`` here made it)."""

    def __setattr__(self, name: str, value) -> None:
        if (_HOME.get(name) == f"{__name__}.{name}" and isinstance(value, types.ModuleType)
                and value.__name__ == _HOME[name]):  # fmt: skip
            value = getattr(value, name)
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package
