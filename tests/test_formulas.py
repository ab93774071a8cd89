"""Each formula of the paper against values worked out by hand."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from dynnet import Material, formulas
from dynnet.errors import InputError


def test_stiffness_and_compliance_by_hand():
    """k = 2, h = 0.25: K_inv = (1/2)[[1,-1/4,-1/4],...], K = 3.2 [[3/4,1/4,1/4],...] (2.9)."""
    m = Material(2.0, 0.25)
    np.testing.assert_allclose(
        m.K_inv, 0.5 * np.array([[1, -0.25, -0.25], [-0.25, 1, -0.25], [-0.25, -0.25, 1]])
    )
    np.testing.assert_allclose(m.K, np.array([[2.4, 0.8, 0.8], [0.8, 2.4, 0.8], [0.8, 0.8, 2.4]]))


@given(k=st.floats(1e-3, 1e3), h=st.floats(-0.99, 0.499))
def test_K_inv_times_K_is_identity_for_valid_h(k, h):
    """K_inv K = I for every k > 0 and h in (-1, 0.5) (section 2.9)."""
    m = Material(k, h)
    np.testing.assert_allclose(m.K_inv @ m.K, np.eye(3), atol=1e-8 / (1 - 2 * h))


@pytest.mark.parametrize(
    "k, h, field",
    [
        (0.0, 0.0, "k"),
        (-1.0, 0.0, "k"),
        (float("nan"), 0.0, "k"),
        (float("inf"), 0.0, "k"),
        (1.0, 0.5, "h"),
        (1.0, 0.7, "h"),
        (1.0, -1.0, "h"),
        (1.0, float("nan"), "h"),
    ],
)
def test_material_rejects_out_of_range_with_the_rule(k, h, field):
    with pytest.raises(InputError) as error:
        Material(k, h)
    message = str(error.value)
    assert message.startswith(f"{field} = ")
    assert ("(-1, 0.5)" in message) if field == "h" else ("> 0" in message)


def test_material_rejects_non_numbers():
    with pytest.raises(InputError, match="real number"):
        Material("1", 0.0)
    with pytest.raises(InputError, match="real number"):
        Material(True, 0.0)


def test_internal_signal_by_hand():
    """0.5 K (d_source - d_target) with k = 2, h = 1/4, d_target = (1, 0, 0), d_source = 0."""
    K = Material(2.0, 0.25).K
    s = formulas.internal_signal(K, 0.5, np.zeros(3), np.array([1.0, 0, 0]))
    np.testing.assert_allclose(s, [-1.2, -0.4, -0.4])


def test_internal_signal_restores_a_target_displaced_alone():
    """The force on a displaced target points back to rest: d_target . s < 0 (paper-findings 1)."""
    d = np.array([0.3, -0.2, 0.1])
    s = formulas.internal_signal(Material(1.5, 0.3).K, 1.0, np.zeros(3), d)
    assert float(d @ s) < 0


def test_internal_weight_table():
    """(1/2)^(Status_n Status_m): 1/2 only when both ends move (2.11)."""
    assert [formulas.internal_weight(a, b) for a, b in [(1, 1), (1, 0), (0, 1), (0, 0)]] == [
        0.5,
        1.0,
        1.0,
        1.0,
    ]
    np.testing.assert_array_equal(
        formulas.internal_weight(np.array([1, 0]), np.array([1, 1])), [0.5, 1.0]
    )


def test_external_signal_divides_by_chi2_count():
    np.testing.assert_allclose(formulas.external_signal(np.array([3.0, 6, 9]), 3, 1), [1, 2, 3])
    np.testing.assert_allclose(formulas.external_signal(np.array([3.0, 6, 9]), 3, 0), [0, 0, 0])


def test_step_size_schedule():
    """alpha = gamma^(beta chi3 + 1): gamma = 0.5, beta = 1 gives 1/2, 1/4, 1/8 (2.9)."""
    np.testing.assert_allclose(formulas.step_size(np.arange(3), 0.5, 1.0), [0.5, 0.25, 0.125])
    assert formulas.step_size(7, 0.1, 0.0) == pytest.approx(0.1)


def test_transition_by_hand():
    """chi1 + Status alpha K_inv F with k = 2, h = 0 (2.9)."""
    x = formulas.transition(
        np.array([1.0, 1, 1]), 1, 0.1, Material(2.0).K_inv, np.array([2.0, -4.0, 0.0])
    )
    np.testing.assert_allclose(x, [1.1, 0.8, 1.0])
    rows = formulas.transition(np.zeros((2, 3)), np.array([1, 0]), 0.5, np.eye(3), np.ones((2, 3)))
    np.testing.assert_allclose(rows, [[0.5, 0.5, 0.5], [0, 0, 0]])


def test_correction_and_weight_by_hand():
    """k_self = 1, k_other = 3: the node moves 3/4 of its depth (2.9)."""
    w = formulas.correction_weight(1.0, 3.0)
    assert w == 0.75
    x = formulas.correction(np.array([1.0, 0, 0]), 1, w, np.array([0.6, 0, 0.4]))
    np.testing.assert_allclose(x, [0.7, 0, 0.3])
    assert np.array_equal(formulas.correction(np.ones(3), 0, w, np.zeros(3)), np.ones(3))


def test_correspondence_target_and_depth_by_hand():
    positions = np.array([[0.0, 0, 0], [1.0, 1, 0], [3.0, 1, 0]])
    target = formulas.correspondence_target(positions, np.array([1, 2]), np.array([0.5, 0.5]))
    np.testing.assert_allclose(target, [2, 1, 0])
    np.testing.assert_allclose(formulas.penetration_depth(positions[0], target), [2, 1, 0])
    assert formulas.vector_norm(np.array([[3.0, 4.0, 0.0]]))[0] == 5.0
