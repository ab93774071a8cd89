"""How large a step the rounds can take: the spectrum of the network's iteration (section 2.9).

Within one object ``K_inv K = I``, so one round of the transition without contact is a Richardson
(Jacobi) step ``d <- d - alpha L d`` on the graph Laplacian ``L`` of the internal edges, weighted by
the edge factors, restricted to the mobile nodes (fixed nodes only add to the diagonal). The round
is stable only when ``alpha * lambda_max(L) < 2`` (paper-findings item 4: the paper's
``alpha = 0.1`` is past that limit on its own scene), and it contracts the slowest mode only by
``1 - alpha * lambda_min`` a round.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import ArpackError, ArpackNoConvergence, eigsh

from dynnet.network import DynamicNetwork
from dynnet.solve.laplacian import weighted_laplacian


@dataclass(frozen=True)
class Spectrum:
    """Extreme eigenvalues of the mobile-node Laplacian and the step sizes they allow.

    ``alpha_limit = 2 / lambda_max``: any constant ``alpha`` above it diverges without contact.
    ``heavy_ball_alpha`` and ``heavy_ball_mu`` are Polyak's optimal heavy-ball parameters for the
    spectrum ``[lambda_min, lambda_max]``.
    """

    lambda_max: float
    lambda_min: float | None = None

    def _smallest(self) -> float:
        if self.lambda_min is None:
            raise ValueError("this Spectrum was estimated without lambda_min (smallest=False)")
        return self.lambda_min

    @property
    def alpha_limit(self) -> float:
        return 2.0 / self.lambda_max

    @property
    def heavy_ball_alpha(self) -> float:
        return 4.0 / (np.sqrt(self.lambda_max) + np.sqrt(self._smallest())) ** 2

    @property
    def heavy_ball_mu(self) -> float:
        root = np.sqrt(self.lambda_max / self._smallest())
        return float(((root - 1.0) / (root + 1.0)) ** 2)


def mobile_laplacian(network: DynamicNetwork, weights: np.ndarray | None = None) -> sp.csr_matrix:
    """The weighted graph Laplacian of the internal edges
    (:func:`dynnet.solve.laplacian.weighted_laplacian`), mobile rows and columns only.

    ``weights`` are the edge factors (default: the network's ``(1/2)^(Status Status)``).
    """
    mobile = np.flatnonzero(network.status == 1)
    return weighted_laplacian(network, weights)[mobile][:, mobile]


def spectrum(
    network: DynamicNetwork, weights: np.ndarray | None = None, *, smallest: bool = True
) -> Spectrum:
    """Estimate ``lambda_max`` and (unless ``smallest=False``) ``lambda_min`` of
    :func:`mobile_laplacian` (Lanczos).

    A free-floating object (no fixed node) has ``lambda_min = 0``; its smallest *positive*
    eigenvalue is not sought: ``lambda_min`` is then reported as a small fraction of
    ``lambda_max``, which keeps the heavy-ball parameters finite.

    >>> import numpy as np
    >>> from dynnet import DynamicNetwork, Material
    >>> net = DynamicNetwork.from_arrays(np.eye(4, 3), [0, 0, 1, 1], [0, 1, 1, 0],
    ...                                  [[0, 1], [2, 3]], Material(1.0))
    >>> s = spectrum(net)
    >>> float(s.lambda_max), s.alpha_limit
    (1.0, 2.0)
    """
    L = mobile_laplacian(network, weights)
    size = L.shape[0]
    if size == 0:
        return Spectrum(1.0, 1.0)
    if size <= 64:
        values = np.linalg.eigvalsh(L.toarray())
        top, bottom = float(values[-1]), float(values[0]) if smallest else None
    else:
        start = np.ones(size)  # a fixed start vector: the same alpha every run
        try:
            top = float(eigsh(L, k=1, which="LA", return_eigenvectors=False, tol=1e-3,
                              v0=start)[0])  # fmt: skip
        except ArpackNoConvergence as error:  # pragma: no cover - safety net
            top = float(np.max(error.eigenvalues))
        except ArpackError:  # L @ ones = 0 when no node is fixed: start off the null space
            start = np.linspace(1.0, 2.0, size)
            top = float(eigsh(L, k=1, which="LA", return_eigenvectors=False, tol=1e-3,
                              v0=start)[0])  # fmt: skip
        bottom = None
        try:
            if smallest:
                bottom = float(eigsh(L, k=1, sigma=-1e-6 * top, which="LM",
                                     return_eigenvectors=False, tol=1e-3, v0=start)[0])  # fmt: skip
        except (ArpackNoConvergence, RuntimeError):  # singular: a free object
            bottom = 0.0
    top = max(top, 1e-12)
    return Spectrum(top, None if bottom is None else max(bottom, 1e-6 * top))
