"""The files on disk: a run's results (and their summary), its checkpoint and its trace, the
exports (GraphML, meshes, CSV, VTK) and the atomic writes they all use."""

from dynnet import _lazy_submodules

__getattr__ = _lazy_submodules(__name__)
