import numpy as np
import pytest

from fem.elements import P_MAX, P_MIN, n_local, reference_basis


@pytest.mark.parametrize("p", range(P_MIN, P_MAX + 1))
def test_nodal_interpolation(p):
    """Hermite functions take their unit value or slope at their own node only."""
    ends = np.array([0.0, 1.0])
    value, slope = reference_basis(p, ends, 0), reference_basis(p, ends, 1)
    expected_value = np.zeros((2, n_local(p)))
    expected_value[0, 0] = expected_value[1, 2] = 1.0
    expected_slope = np.zeros((2, n_local(p)))
    expected_slope[0, 1] = expected_slope[1, 3] = 1.0
    # polynomials of degree <= 8 on [0, 1] evaluated in double precision: round-off only
    np.testing.assert_allclose(value, expected_value, atol=1e-14)
    np.testing.assert_allclose(slope, expected_slope, atol=1e-14)


@pytest.mark.parametrize("p", range(4, P_MAX + 1))
def test_interior_modes_are_hierarchical_and_independent(p):
    xi = np.linspace(0, 1, 50)
    H = reference_basis(p, xi, 0)
    assert np.linalg.matrix_rank(H) == n_local(p)
    # the first four functions do not depend on p: adding degree keeps the old space
    np.testing.assert_allclose(H[:, :4], reference_basis(3, xi, 0))
    np.testing.assert_allclose(H[:, : n_local(p - 1)], reference_basis(p - 1, xi, 0))


def test_rigid_motions_are_reproduced():
    """w = 1 and w = xi are exact: translation and rotation of an element."""
    xi = np.linspace(0, 1, 7)
    H = reference_basis(5, xi, 0)
    translation = np.zeros(n_local(5))
    translation[[0, 2]] = 1
    rotation = np.zeros(n_local(5))
    rotation[[1, 2, 3]] = 1  # w_1 = 0, w_x = 1 everywhere (unit length), w_2 = 1
    np.testing.assert_allclose(H @ translation, 1.0, atol=1e-14)
    np.testing.assert_allclose(H @ rotation, xi, atol=1e-14)


def test_degree_out_of_range():
    with pytest.raises(ValueError, match=r"p: expected an integer in 3\.\.8"):
        reference_basis(9, np.zeros(1), 0)
