"""The solvers (sections 2.9-2.12): :func:`dynnet.run`, the synchronous rounds and their
engines, the direct solver of the converging mode, the modes and their options, the step's
stability, what a run returns and the warnings it gives."""

from dynnet import _lazy_submodules

__getattr__ = _lazy_submodules(__name__)
