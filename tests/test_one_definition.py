"""One definition per rule, and the numbers unchanged by it.

The contact force distribution (:func:`dynnet.contact.force.distribute`), the weighted Laplacian
(:func:`dynnet.solve.laplacian.weighted_laplacian`), the internal force on every node
(:class:`dynnet.solve.laplacian.InternalForces`) and ``K`` / ``K_inv`` (:class:`dynnet.Material`,
from
:mod:`dynnet.formulas`) are each written once; both round engines and the direct solver call them.

Byte-identical: the paper's scene is run for 6 rounds on both round engines in both modes, and
solved directly, and a SHA-256 of every array of its ``state.npz`` (names, dtypes, shapes,
bytes: :func:`state_digest`) is compared with a pinned digest. The round engines' digests were
computed from main's code at commit cf736d4, before the rules were merged into one place (numpy
2.4.6, scipy 1.17.1): they are unchanged. The direct solver's state is unchanged too but for
``history_max_force``: its force measure now comes from the rounds' internal force
(:class:`~dynnet.solve.laplacian.InternalForces`) instead of its own ``-K (L d)``, which differs by
1.3e-15 relative (7e-15 absolute) in the last bits; positions, contact forces and every other
array are byte-identical to main's (main's digest: 84ceb055...). The converging mode's digests
were pinned again when the crease rows (:mod:`dynnet.contact.creases`) changed its rounds; the
merge was checked array by array against the contact branch's own state (equal but for the new
``depth`` array and ``history_penetrating``, which now counts depths beyond eps1, and the direct
solver's ``history_max_force`` above). Digests depend on the floating
point libraries: with other numpy / scipy versions the comparison is skipped (saying so), and
the engines are still compared with each other, which holds everywhere.
"""

from __future__ import annotations

import hashlib

import numpy as np
import pytest
import scipy

from dynnet import Correspondences, DynamicNetwork, Material
from dynnet.contact.force import contact_nodes, distribute, forces_on_nodes
from dynnet.files.results import state_arrays
from dynnet.scenarios import load_scenario
from dynnet.solve.direct import _Model
from dynnet.solve.laplacian import InternalForces, weighted_laplacian
from dynnet.solve.measures import internal_weights
from dynnet.solve.stability import mobile_laplacian

#: the numpy and scipy versions the digests were computed with
PINNED_WITH = ("2.4.6", "1.17.1")
ROUNDS = 6
#: SHA-256 of state.npz's arrays, by (mode, engine) (see the module doc)
PINNED = {
    ("converging", "object"): "6f7886be248584f9ca94283d460c654ca0a315960cd19e2562f50d96e03fa99a",
    ("converging", "vectorized"): "41b22d2abcf43f12512aec20e00b7406757ba1592502449695bf0b5bbe36daff",  # noqa: E501
    ("paper", "object"): "4c9c59201c3d56295cb1630c65af907f0c96db0ace54be683b553fe6b474ce7f",
    ("paper", "vectorized"): "3561355be01b06b03e31588be581a99dfd7f9e2ac354fa67e6f54da515a9776d",
    ("converging", "direct"): "415f09d03b3a3f99301f9f92326d9dacd927b1037c72736493efb11dc2436aa6",
}  # fmt: skip


def state_digest(arrays: dict[str, np.ndarray]) -> str:
    """SHA-256 over every array (name, dtype, shape, bytes), in name order."""
    digest = hashlib.sha256()
    for name in sorted(arrays):
        array = np.ascontiguousarray(arrays[name])
        digest.update(name.encode())
        digest.update(array.dtype.str.encode())
        digest.update(str(array.shape).encode())
        digest.update(array.tobytes())
    return digest.hexdigest()


@pytest.fixture(scope="module")
def paper_runs():
    scenario = load_scenario("paper")
    runs = {}
    for mode, engine in PINNED:
        rounds = 50 if engine == "direct" else ROUNDS
        runs[mode, engine] = scenario.run(mode=mode, engine=engine, max_rounds=rounds)
    return runs


@pytest.mark.parametrize("key", list(PINNED), ids=["-".join(k) for k in PINNED])
def test_the_paper_scene_state_is_byte_identical_to_the_pinned_digest(paper_runs, key):
    if (np.__version__, scipy.__version__) != PINNED_WITH:
        pytest.skip(f"digests pinned with numpy/scipy {PINNED_WITH}, here "
                    f"{(np.__version__, scipy.__version__)}")  # fmt: skip
    assert state_digest(state_arrays(paper_runs[key])) == PINNED[key]


@pytest.mark.parametrize("mode", ["converging", "paper"])
def test_both_round_engines_give_the_same_state_on_the_paper_scene(paper_runs, mode):
    one, other = (
        state_arrays(paper_runs[mode, "object"]),
        state_arrays(paper_runs[mode, "vectorized"]),
    )
    assert one.keys() == other.keys()
    for name in one:
        if one[name].dtype.kind in "fc":
            np.testing.assert_allclose(one[name], other[name], rtol=1e-9, atol=1e-9, err_msg=name)
        else:
            np.testing.assert_array_equal(one[name], other[name], err_msg=name)


def test_the_direct_solver_and_the_rounds_measure_the_same_internal_force(paper_runs):
    """The direct solver's ``-A d`` is the rounds' internal force, and is ``-K (L d)``."""
    network = paper_runs["converging", "direct"].network
    weights = internal_weights(network, "paper")
    d = network.positions() - network.rest_positions
    model = _Model(network, weights)
    force = InternalForces(network, weights)(d)
    np.testing.assert_array_equal(model.internal_forces(d), force)
    K = np.stack([m.K for m in network.materials])[network.object_index]
    expected = -np.einsum("nab,nb->na", K, weighted_laplacian(network, weights) @ d)
    np.testing.assert_allclose(force, expected, rtol=1e-12, atol=1e-12 * np.abs(expected).max())


def small_network(h: float = 0.2) -> DynamicNetwork:
    rng = np.random.default_rng(3)
    P = rng.normal(size=(8, 3))
    return DynamicNetwork.from_arrays(
        P, [0, 0, 0, 0, 1, 1, 1, 1], [0, 1, 1, 1, 1, 1, 0, 1],
        [[0, 1], [1, 2], [2, 3], [0, 3], [4, 5], [5, 6], [6, 7]],
        [Material(2.0, h), Material(5.0, -0.3)],
    )  # fmt: skip


def test_the_laplacian_is_one_matrix_for_the_stability_analysis_and_the_direct_solver():
    network = small_network()
    weights = internal_weights(network, "paper")
    L = weighted_laplacian(network, weights)
    mobile = np.flatnonzero(network.status == 1)
    assert (mobile_laplacian(network, weights) != L[mobile][:, mobile]).nnz == 0
    assert (_Model(network, weights).laplacian != L).nnz == 0
    np.testing.assert_array_equal(L @ np.ones(network.n_nodes), np.zeros(network.n_nodes))


def test_K_and_its_inverse_come_from_the_material_in_the_direct_solver():
    """Bit for bit: ``np.linalg.inv(K)`` differs from ``Material.K_inv`` in the last bits for
    ``h != 0`` (1e-17 to 2e-16 here), so a second inverse would show."""
    network = small_network(h=0.2)
    model = _Model(network, internal_weights(network, "paper"))
    for o, material in enumerate(network.materials):
        np.testing.assert_array_equal(model.K[o], material.K)
        np.testing.assert_array_equal(model.K_inv[o], material.K_inv)
    assert not np.array_equal(np.linalg.inv(network.materials[0].K), network.materials[0].K_inv)


def test_the_contact_distribution_puts_equal_and_opposite_forces_on_each_contact():
    """Per contact, ``+lambda n`` on the vertex and ``-beta_m lambda n`` on corner ``m``: they sum
    to zero, and :func:`forces_on_nodes` is :func:`distribute` over :func:`contact_nodes`."""
    rng = np.random.default_rng(5)
    beta = rng.dirichlet(np.ones(3), size=4)
    normals = rng.normal(size=(4, 3))
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    corr = Correspondences.on_triangles(
        np.array([0, 1, 2, 3]), np.array([[4, 5, 6], [5, 6, 7], [4, 6, 7], [4, 5, 7]]), beta,
        np.arange(4), normals, -rng.uniform(0, 0.1, size=4),
    )  # fmt: skip
    lam = rng.uniform(0.5, 2.0, size=4)
    total = forces_on_nodes(8, corr, lam)
    np.testing.assert_allclose(total.sum(axis=0), 0.0, atol=1e-12)
    np.testing.assert_allclose(total[:4], lam[:, None] * normals, rtol=1e-15)
    nodes, coefficients = contact_nodes(corr)
    np.testing.assert_array_equal(total, distribute(8, nodes, coefficients, corr.normals, lam))
