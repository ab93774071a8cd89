"""The internal edges as one weighted graph (sections 2.4.1, 2.11): its Laplacian and the internal
force on every node, each built here once.

* :func:`weighted_laplacian`: ``L = D - W`` with ``W`` the internal edges weighted by their factors
  (``(1/2)^(Status Status)`` or a mode's); the stability analysis (:mod:`dynnet.solve.stability`)
  takes its mobile block, the direct solver (:mod:`dynnet.solve.direct`) factors it object by
  object.
* :class:`InternalForces`: the sum of the internal signals ``c K (d_source - d_target)``
  (:func:`dynnet.formulas.internal_signal`) on the edges directed toward every node, on whole
  arrays; the vectorised engine's rounds and the direct solver's force measure call it. The object
  engine evaluates the same formula edge by edge (:class:`dynnet.edges.InternalEdge`).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from dynnet import formulas
from dynnet.errors import require
from dynnet.network import DynamicNetwork


def _read_only(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


def weighted_laplacian(network: DynamicNetwork, weights: np.ndarray | None = None) -> sp.csr_matrix:
    """``L = D - W``, ``(n, n)``, of the internal edges, every node.

    ``weights`` are the factors of the rows of ``network.internal_edges`` (default: the network's,
    :meth:`DynamicNetwork.internal_weights`); ``D`` holds each node's summed factors.

    >>> from dynnet import DynamicNetwork, Material
    >>> net = DynamicNetwork.from_arrays(np.eye(4, 3), [0, 0, 1, 1], [0, 1, 1, 1],
    ...                                  [[0, 1], [2, 3]], Material(1.0))
    >>> weighted_laplacian(net).toarray()
    array([[ 1. , -1. ,  0. ,  0. ],
           [-1. ,  1. ,  0. ,  0. ],
           [ 0. ,  0. ,  0.5, -0.5],
           [ 0. ,  0. , -0.5,  0.5]])
    """
    n = network.n_nodes
    w = network.internal_weights() if weights is None else np.asarray(weights, dtype=float)
    i, j = network.internal_edges.reshape(-1, 2).T
    adjacency = sp.coo_matrix((np.r_[w, w], (np.r_[i, j], np.r_[j, i])), shape=(n, n)).tocsr()
    return (sp.diags(np.asarray(adjacency.sum(axis=1)).ravel()) - adjacency).tocsr()


class InternalForces:
    """The internal force on every node, ``(n, 3)``, from the displacements ``d = chi1 - P``
    (section 2.11): the sum over the edges directed toward ``v`` of
    ``formulas.internal_signal(K, c, d_source, d_v)``.

    The signal is linear in both ``d``, so that sum is ``internal_signal(K, 1, sum of c d_source,
    (sum of c) d_v)``: a weighted adjacency (row ``v``: the factors of the edges toward ``v``)
    and its row sums, built once.

    Parameters
    ----------
    network : DynamicNetwork
    internal_weights : (m,) float, optional
        The factor of every row of ``network.internal_edges`` (default: the paper's
        ``(1/2)^(Status_n Status_m)``, :func:`dynnet.formulas.internal_weight`).

    Attributes
    ----------
    source, target : (2m,) int
        Both directions of every internal edge; the edge ``source -> target`` carries the force on
        ``target``. Sorted by (object, target, source).
    edge_weight : (2m,) float
        The factor of each directed edge.
    """

    def __init__(self, network: DynamicNetwork, internal_weights: np.ndarray | None = None):
        n = network.n_nodes
        obj, status = network.object_index, network.status
        edges = network.internal_edges.reshape(-1, 2)
        source = np.concatenate([edges[:, 0], edges[:, 1]]).astype(np.int64)
        target = np.concatenate([edges[:, 1], edges[:, 0]]).astype(np.int64)
        if internal_weights is None:
            weight = np.asarray(formulas.internal_weight(status[source], status[target]), float)
        else:
            given = np.asarray(internal_weights, dtype=float)
            require(given.shape == (len(edges),), "internal_weights.shape", given.shape,
                    f"must be ({len(edges)},), one per internal edge")  # fmt: skip
            weight = np.concatenate([given, given])
        order = np.lexsort((source, target, obj[source]))  # object, then target, then source
        self.source = _read_only(source[order])
        self.target = _read_only(target[order])
        self.edge_weight = _read_only(weight[order])
        self._object_K = [(np.flatnonzero(obj == o), material.K)
                          for o, material in enumerate(network.materials)]  # fmt: skip
        self._toward = sp.csr_matrix((self.edge_weight, (self.target, self.source)), shape=(n, n))
        self._weight_toward = np.asarray(self._toward.sum(axis=1)).reshape(n)

    def __call__(self, d: np.ndarray) -> np.ndarray:
        """The force on every node at displacements ``d`` ``(n, 3)``; equal to the sum of the
        object engine's edge signals to rounding (it adds them one by one)."""
        source_sum = self._toward @ d
        target_sum = self._weight_toward[:, None] * d
        total = np.empty_like(source_sum)
        for group, K in self._object_K:
            total[group] = formulas.internal_signal(K, 1.0, source_sum[group], target_sum[group])
        return total
