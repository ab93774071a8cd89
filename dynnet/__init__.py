"""dynnet: dynamic networks for the deformation of penetrating 3D objects.

A reference implementation of E. Arbabi, "Dynamic Network: Graphical Deformation of Penetrated
Objects". See docs/formalism.md for the map from the paper's sections to this package.
"""

from dynnet.collision.base import Correspondences, Detector, FunctionDetector, Topology
from dynnet.edges import ExternalEdge, InternalEdge
from dynnet.errors import DetectorError, DynnetError, InputError
from dynnet.explain import Explanation, explain
from dynnet.material import Material
from dynnet.network import DynamicNetwork
from dynnet.nodes import NeighbourState, Node
from dynnet.scheduler import ConstantStep, GammaBetaStep, RoundRecord, RunResult, Scheduler, run
from dynnet.trace import Trace

__version__ = "0.1.0"

__all__ = [
    "ConstantStep", "Correspondences", "Detector", "DetectorError", "DynamicNetwork",
    "DynnetError", "Explanation", "ExternalEdge", "FunctionDetector", "GammaBetaStep", "InputError",
    "InternalEdge", "Material", "NeighbourState", "Node", "RoundRecord", "RunResult",
    "Scheduler", "Topology", "Trace", "explain", "run",
]  # fmt: skip
