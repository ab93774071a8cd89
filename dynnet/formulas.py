"""The paper's equations, one function each.

Every function broadcasts: it takes one node's ``(3,)`` vectors or whole ``(n, 3)`` arrays alike,
so the object engine (one call per node or edge) and the vectorised engine (one call per round)
evaluate the *same* code. Matrices may be ``(3, 3)`` or stacked ``(n, 3, 3)``.

Conventions (docs/formalism.md explains each choice):

* ``d = chi1 - P`` is a node's displacement from rest.
* An edge directed toward a node carries a force *on* that node (section 2.7).
* The internal signal of section 2.11 is read as the force on ``v_n`` from ``v_m``:
  ``c K (d_m - d_n)``. Read the other way it would push nodes away from rest (positive feedback).
"""

from __future__ import annotations

import numpy as np


def _apply(matrix: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """``matrix @ vector`` for one or many matrices and vectors (broadcasting)."""
    matrix = np.asarray(matrix)
    if matrix.ndim == 2:  # one matrix for every vector: a plain product, the fastest form
        return np.asarray(vectors) @ matrix.T
    return np.einsum("...ij,...j->...i", matrix, vectors, optimize=True)


def _per_row(scalars) -> np.ndarray:
    """Scalars (one, or one per row) shaped to multiply ``(..., 3)`` vectors row by row."""
    return np.asarray(scalars, dtype=float)[..., None]


# --- Section 2.9: force-displacement relation -------------------------------------------------


def stiffness_matrix(k: float, h: float) -> np.ndarray:
    """``K = k / (1 - h - 2h^2) [[1-h, h, h], [h, 1-h, h], [h, h, 1-h]]`` (section 2.9).

    >>> stiffness_matrix(1.0, 0.0)
    array([[1., 0., 0.],
           [0., 1., 0.],
           [0., 0., 1.]])
    """
    scale = k / (1.0 - h - 2.0 * h * h)
    return scale * ((1.0 - 2.0 * h) * np.eye(3) + h * np.ones((3, 3)))


def compliance_matrix(k: float, h: float) -> np.ndarray:
    """``K_inv = (1/k) [[1, -h, -h], [-h, 1, -h], [-h, -h, 1]]`` (section 2.9).

    >>> compliance_matrix(2.0, 0.5)
    array([[ 0.5 , -0.25, -0.25],
           [-0.25,  0.5 , -0.25],
           [-0.25, -0.25,  0.5 ]])
    """
    return ((1.0 + h) * np.eye(3) - h * np.ones((3, 3))) / k


def step_size(chi3: np.ndarray | int, gamma: float, beta: float) -> np.ndarray | float:
    """``alpha = gamma ** (beta * chi3 + 1)`` (section 2.9).

    >>> step_size(0, 0.1, 0.0), step_size(3, 0.5, 1.0)
    (0.1, 0.0625)
    """
    alpha = gamma ** (beta * np.asarray(chi3, dtype=float) + 1.0)
    return alpha if alpha.ndim else float(alpha)


def transition(
    chi1: np.ndarray,
    status: np.ndarray | int,
    alpha: np.ndarray | float,
    K_inv: np.ndarray,
    total_force: np.ndarray,
) -> np.ndarray:
    """``chi1(t') = chi1(t) + Status * alpha * K_inv * F`` (section 2.9).

    ``total_force`` is ``s(v,in)`` plus every signal on an edge directed toward the node.

    >>> transition(np.zeros(3), 1, 0.5, np.eye(3), np.array([2.0, 0.0, -4.0]))
    array([ 1.,  0., -2.])
    >>> transition(np.zeros(3), 0, 0.5, np.eye(3), np.array([2.0, 0.0, -4.0]))
    array([0., 0., 0.])
    """
    return chi1 + _per_row(np.multiply(status, alpha)) * _apply(K_inv, total_force)


def correspondence_target(
    positions: np.ndarray, targets: np.ndarray, weights: np.ndarray
) -> np.ndarray:
    """The point a node is pulled toward: ``(1/#chi2) sum_{w in chi2} chi1(w)`` (2.9, 2.10).

    ``targets`` are node ids, ``weights`` their weights (``1 / #chi2`` each for the paper's mean).
    One node: ``targets`` and ``weights`` of shape ``(m,)``, result ``(3,)``.

    >>> pos = np.array([[0.0, 0, 0], [2.0, 0, 0], [0.0, 4, 0]])
    >>> correspondence_target(pos, np.array([1, 2]), np.array([0.5, 0.5]))
    array([1., 2., 0.])
    """
    return np.einsum("...m,...mi->...i", weights, positions[targets])


def correction_weight(k_self: np.ndarray | float, k_other: np.ndarray | float):
    """The share of the depth a node moves: ``k_other / (k_self + k_other)`` (section 2.9).

    Equal stiffness gives the paper's 1/2; the stiffer object moves less.

    >>> correction_weight(3.0, 1.0)
    0.25
    """
    return k_other / (k_self + k_other)


def correction(
    chi1_prime: np.ndarray,
    status: np.ndarray | int,
    weight: np.ndarray | float,
    target: np.ndarray,
) -> np.ndarray:
    """``chi1(t+1) = chi1(t') + w * Status * (-chi1(t') + target)`` (sections 2.9, 2.10).

    ``target`` is :func:`correspondence_target` of the node's chi2; ``w`` is 1/2 or
    :func:`correction_weight`.

    >>> correction(np.zeros(3), 1, 0.5, np.array([2.0, 0.0, 0.0]))
    array([1., 0., 0.])
    """
    return chi1_prime + _per_row(np.multiply(status, weight)) * (target - chi1_prime)


# --- Section 2.11: output functions -----------------------------------------------------------


def internal_weight(status_n: np.ndarray | int, status_m: np.ndarray | int):
    """``(1/2) ** (Status_n * Status_m)``: the force is shared when both ends are mobile (2.11).

    >>> internal_weight(1, 1), internal_weight(1, 0), internal_weight(0, 0)
    (0.5, 1.0, 1.0)
    """
    weight = 0.5 ** np.multiply(status_n, status_m)
    return weight if np.ndim(weight) else float(weight)


def internal_signal(
    K: np.ndarray, weight: np.ndarray | float, d_source: np.ndarray, d_target: np.ndarray
) -> np.ndarray:
    """The force on the target of an internal edge: ``c K (d_source - d_target)`` (section 2.11).

    In the paper's notation, for ``I(e) = (v_n, v_m)`` the target is ``v_n`` and the source
    ``v_m``. It restores: a target displaced alone is pulled back toward rest.

    >>> internal_signal(np.eye(3), 0.5, np.zeros(3), np.array([1.0, 0.0, 0.0]))
    array([-0.5, -0. , -0. ])
    """
    return _per_row(weight) * _apply(K, d_source - d_target)


def external_signal(
    internal_force_on_source: np.ndarray,
    correspondence_count: np.ndarray | int,
    omega: np.ndarray | int,
) -> np.ndarray:
    """``omega * (sum of internal signals toward v_m) / #chi2(v_m)`` (section 2.11).

    The source ``v_m`` passes the internal force it carries to the target ``v_n``; ``omega`` is 1
    when ``v_m`` is in ``chi2(v_n)``, else 0. ``correspondence_count`` is the divisor,
    ``#chi2(v_m)``, or 1 when that is 0 (see :class:`dynnet.edges.ExternalEdge`). The conserving
    split passes the weight of ``v_m`` in ``chi2(v_n)`` as ``omega`` and the total weight on ``v_m``
    as the divisor.

    >>> external_signal(np.array([0.0, 0.0, 3.0]), 3, 1)
    array([0., 0., 1.])
    """
    return _per_row(np.divide(omega, correspondence_count)) * internal_force_on_source


# --- Section 2.12: termination ----------------------------------------------------------------


def penetration_depth(chi1: np.ndarray, target: np.ndarray) -> np.ndarray:
    """``-chi1 + (1/#chi2) sum_{w in chi2} chi1(w)``, the depth vector of section 2.12.

    >>> penetration_depth(np.zeros(3), np.array([0.0, 0.0, 2.0]))
    array([0., 0., 2.])
    """
    return target - chi1


def vector_norm(vectors: np.ndarray) -> np.ndarray:
    """Euclidean norm over the last axis: how section 2.12's vector inequalities are measured."""
    return np.sqrt(np.einsum("...i,...i->...", vectors, vectors))


# --- The converging mode: contact forces carried as node state ----------------------------------
# Not in the paper: docs/converging.md derives them. A contact row c joins a vertex v to the point
# sum_m beta_m x_m of a triangle of another object, with unit normal n and gap g = n . (x_v - that
# point). The vertex carries the contact force magnitude lambda >= 0 as extra state.


def contact_signal(coefficient, force, normal) -> np.ndarray:
    """The force a contact puts on one of its nodes: ``coefficient * lambda * n``.

    The coefficient is ``+1`` for the vertex and ``-beta_m`` for corner ``m`` of the triangle it
    touches, so the forces of one contact sum to zero (action = reaction).

    >>> contact_signal(-0.25, 2.0, np.array([0.6, 0.0, 0.8]))
    array([-0.3,  0. , -0.4])
    """
    return _per_row(np.multiply(coefficient, force)) * normal


def contact_force_update(force, gap, alpha, compliance, omega=1.0):
    """``lambda_new = max(0, lambda - omega g / (alpha D))``: a projected step that closes the gap.

    ``D`` is :func:`contact_compliance`; for a lone contact one step closes ``g`` exactly.

    >>> contact_force_update(1.0, -0.5, 0.1, 2.0)
    3.5
    >>> contact_force_update(1.0, 0.5, 0.1, 2.0)
    0.0
    """
    updated = np.maximum(0.0, force - omega * np.divide(gap, np.multiply(alpha, compliance)))
    return updated if np.ndim(updated) else float(updated)


def contact_compliance(coefficients, normal_compliance, shares) -> np.ndarray:
    """``D_c = sum_j |coef_j| (n^T M_inv(j) n) a(j)`` over a contact's nodes ``j`` (mass splitting).

    ``coefficients`` ``(..., 4)`` are ``(1, -beta_1, -beta_2, -beta_3)``, ``normal_compliance``
    ``(..., 4)`` the ``n^T Status(j) K_inv(j) n`` of each node, ``shares`` ``(..., 4)`` the
    ``a(j) = sum of |coef|`` over every contact touching node ``j``. For a lone contact
    ``a(j) = |coef_j|`` and ``D = sum coef_j^2 n^T M_inv n``: the gap change per unit of
    ``alpha lambda``.

    >>> contact_compliance(np.array([1.0, -1.0, 0, 0]), np.array([1.0, 1.0, 1, 1]),
    ...                    np.array([1.0, 1.0, 0, 0]))
    2.0
    """
    value = np.einsum("...j,...j,...j->...", np.abs(coefficients), normal_compliance, shares)
    return value if np.ndim(value) else float(value)


def momentum(chi1_prime, chi1, chi1_previous, mu) -> np.ndarray:
    """Heavy-ball acceleration: ``chi1(t') + mu (chi1(t) - chi1(t-1))``.

    >>> momentum(np.array([1.0, 0, 0]), np.array([0.5, 0, 0]), np.zeros(3), 0.5)
    array([1.25, 0.  , 0.  ])
    """
    return chi1_prime + mu * (chi1 - chi1_previous)


def penetration(depth: np.ndarray, normal: np.ndarray | None = None) -> np.ndarray:
    """How deep a vertex is inside the other object, from its depth vector (section 2.12).

    With vertex correspondences (the paper) the norm of the depth vector; with surface
    correspondences the depth along the outward normal, ``max(0, n . depth)``: a vertex inside the
    contact band but outside the body does not penetrate.

    >>> penetration(np.array([[3.0, 4.0, 0.0]]))
    array([5.])
    >>> penetration(np.array([[0.0, 0, 2], [0, 0, -1]]), np.array([[0.0, 0, 1], [0, 0, 1]]))
    array([2., 0.])
    """
    if normal is None:
        return vector_norm(depth)
    return np.maximum(0.0, np.einsum("...i,...i->...", normal, depth))
