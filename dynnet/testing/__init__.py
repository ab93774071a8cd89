"""Public helpers for property-testing dynnet and your own detectors: hypothesis strategies.

>>> from dynnet.testing import small_networks
>>> from hypothesis import given
>>> @given(small_networks())
... def test_fixed_nodes_unmoved(case): ...
"""

from dynnet.testing.strategies import NetworkCase, ProximityDetector, small_networks

__all__ = ["NetworkCase", "ProximityDetector", "small_networks"]
