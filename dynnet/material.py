"""Section 2.9: the isotropic force-displacement relation of one object.

The paper turns the stress-strain law into a relation between the displacement of a vertex and the
force on it: ``Delta = K_inv F`` and ``F = K Delta`` with ``k = E A0 / L0`` and Poisson's ratio
``h``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dynnet import formulas
from dynnet.errors import require
from dynnet.inspection import Inspectable, fields


@dataclass(frozen=True)
class Material(Inspectable):
    """Stiffness ``k`` and Poisson's ratio ``h`` of one object (section 2.9).

    Parameters
    ----------
    k : float
        The spring constant ``E A0 / L0``; finite and > 0.
    h : float
        Poisson's ratio, in the open interval (-1, 0.5); at 0.5 the matrix ``K`` is singular
        (``1 - h - 2h^2 = 0``).

    Examples
    --------
    >>> m = Material(k=2.0, h=0.25)
    >>> m.K_inv
    array([[ 0.5  , -0.125, -0.125],
           [-0.125,  0.5  , -0.125],
           [-0.125, -0.125,  0.5  ]])
    >>> np.allclose(m.K @ m.K_inv, np.eye(3))
    True
    """

    k: float
    h: float = 0.0

    def __post_init__(self) -> None:
        for name in ("k", "h"):
            value = getattr(self, name)
            require(
                isinstance(value, (int, float, np.floating, np.integer))
                and not isinstance(value, bool),
                name,
                value,
                "must be a real number",
            )
        require(math.isfinite(self.k) and self.k > 0, "k", self.k, "must be finite and > 0")
        require(
            math.isfinite(self.h) and -1.0 < self.h < 0.5,
            "h",
            self.h,
            "Poisson's ratio must lie in the open interval (-1, 0.5); at 0.5, 1 - h - 2h^2 = 0",
        )
        object.__setattr__(self, "k", float(self.k))
        object.__setattr__(self, "h", float(self.h))

    @property
    def K(self) -> np.ndarray:
        """The 3x3 stiffness matrix ``K`` of section 2.9 (force = K @ displacement)."""
        return formulas.stiffness_matrix(self.k, self.h)

    @property
    def K_inv(self) -> np.ndarray:
        """The 3x3 compliance matrix ``K_inv`` of section 2.9 (displacement = K_inv @ force)."""
        return formulas.compliance_matrix(self.k, self.h)

    def _tables(self):
        return [fields("Material", [("k", self.k), ("h", self.h), ("K_inv", self.K_inv.tolist())])]
