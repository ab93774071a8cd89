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
import importlib.machinery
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
    "dynnet.solve.records": ("RoundRecord", "RunResult"),
    "dynnet.solve.runner": ("run",),
    "dynnet.solve.scheduler": ("ConstantStep", "GammaBetaStep", "Scheduler"),
    "dynnet.files.trace": ("Trace",),
}  # fmt: skip
_HOME = {name: module for module, names in _HOMES.items() for name in names}

if TYPE_CHECKING:  # the same names as plain imports, for type checkers and static readers
    from dynnet.collision.base import Correspondences, Detector, FunctionDetector, Topology
    from dynnet.edges import ExternalEdge, InternalEdge
    from dynnet.errors import DetectorError, DynnetError, InputError
    from dynnet.explain import Explanation, explain
    from dynnet.files.trace import Trace
    from dynnet.material import Material
    from dynnet.network import DynamicNetwork
    from dynnet.nodes import NeighbourState, Node
    from dynnet.notebook import show
    from dynnet.solve.records import RoundRecord, RunResult
    from dynnet.solve.runner import run
    from dynnet.solve.scheduler import ConstantStep, GammaBetaStep, Scheduler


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


def _lazy_submodules(package: str):
    """A PEP 562 ``__getattr__`` for ``package``: a submodule reached as an attribute is imported
    on first use (``dynnet.solve.scheduler`` after ``import dynnet``), as for ``dynnet`` itself."""

    def __getattr__(name: str):
        if not name.startswith("_"):
            try:
                return importlib.import_module(f"{package}.{name}")
            except ModuleNotFoundError as error:
                if error.name != f"{package}.{name}":  # it exists; something it needs does not
                    raise
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    return __getattr__


#: Modules moved into subpackages (issue 12): an old path imports the very module of the new one.
_MOVED = {
    "dynnet.runner": "dynnet.solve.runner",
    "dynnet.scheduler": "dynnet.solve.scheduler",
    "dynnet.engines": "dynnet.solve.engines",
    "dynnet.records": "dynnet.solve.records",
    "dynnet.measures": "dynnet.solve.measures",
    "dynnet.laplacian": "dynnet.solve.laplacian",
    "dynnet.multilevel": "dynnet.solve.multilevel",
    "dynnet.modes": "dynnet.solve.modes",
    "dynnet.stability": "dynnet.solve.stability",
    "dynnet.direct": "dynnet.solve.direct",
    "dynnet.diagnostics": "dynnet.solve.diagnostics",
    "dynnet.results": "dynnet.files.results",
    "dynnet.checkpoint": "dynnet.files.checkpoint",
    "dynnet.trace": "dynnet.files.trace",
    "dynnet.summary": "dynnet.files.summary",
    "dynnet.export": "dynnet.files.export",
    "dynnet.vtk_export": "dynnet.files.vtk_export",
    "dynnet.atomic": "dynnet.files.atomic",
}  # fmt: skip


def _moved(name: str) -> str | None:
    """The new path of an old module path (or of a submodule of a moved package), or None."""
    for old, new in _MOVED.items():
        if name == old or name.startswith(old + "."):
            return new + name[len(old) :]
    return None


class _MovedModules:
    """Answers an old module path with the new module itself (imported if need be), so the old
    path, ``monkeypatch.setattr("dynnet.old.name", ...)`` and pickles naming it keep working."""

    def find_spec(self, name, path=None, target=None):
        if _moved(name) is None:
            return None
        return importlib.machinery.ModuleSpec(name, self)

    def create_module(self, spec):
        module = importlib.import_module(_moved(spec.name))
        spec.loader_state = module.__spec__  # the import system sets __spec__ to the old path's
        return module

    def exec_module(self, module) -> None:
        module.__spec__ = module.__spec__.loader_state  # ... and here it gets its own back


sys.meta_path.insert(0, _MovedModules())


sys.modules[__name__].__class__ = _Package
