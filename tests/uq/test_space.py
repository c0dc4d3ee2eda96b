"""The input space: sampling, the Nataf transform and its inverse."""

import numpy as np
import pytest
from pydantic import TypeAdapter
from scipy import stats

from uq.distributions import Distribution
from uq.space import InputSpace


def marginal(**kw):
    return TypeAdapter(Distribution).validate_python(kw)


SPACE = InputSpace(("s", "p", "f"), (marginal(dist="normal", mean=1.0, std=0.05),
                                     marginal(dist="lognormal", mean=7e6, std=2.45e5),
                                     marginal(dist="uniform", low=0.8, high=1.2)),
                   np.array([[1.0, 0.5, 0.0], [0.5, 1.0, -0.3], [0.0, -0.3, 1.0]]))


def test_standard_normal_round_trip():
    z = np.random.default_rng(0).standard_normal((500, 3))
    x = SPACE.from_standard_normal(z)
    np.testing.assert_allclose(SPACE.to_standard_normal(x), z, atol=1e-8)  # CDF round-off


def test_nataf_gives_the_marginals_and_the_normal_correlation():
    """Each marginal is kept; the underlying normals carry the stated correlation
    (the sample correlation's standard error at n = 20000 is (1 - r^2)/sqrt(n) <= 0.007,
    so 4 of them: 0.03)."""
    x = SPACE.from_standard_normal(np.random.default_rng(1).standard_normal((20000, 3)))
    for j, f in enumerate(SPACE.frozen):
        assert stats.kstest(x[:, j], f.cdf).pvalue > 1e-3  # a correct marginal fails 1e-3
    u = np.column_stack([f.cdf(x[:, j]) for j, f in enumerate(SPACE.frozen)])
    r = np.corrcoef(stats.norm.ppf(u).T)
    np.testing.assert_allclose(r, SPACE.correlation, atol=0.03)


def test_a_point_of_the_standard_normal_space():
    """z = 0 is the median of every marginal; z = 1 with no correlation is each
    marginal's 84.13 % point."""
    median = SPACE.from_standard_normal(np.zeros((1, 3)))[0]
    np.testing.assert_allclose(median, [f.median() for f in SPACE.frozen], rtol=1e-12)
    one = SPACE.independent().from_standard_normal(np.ones((1, 3)))[0]
    np.testing.assert_allclose(one, [f.ppf(stats.norm.cdf(1.0)) for f in SPACE.frozen],
                               rtol=1e-12)


def test_designs_through_the_space_and_nominal_values():
    x = SPACE.sample(256, method="lhs", seed=5)
    assert x.shape == (256, 3)
    np.testing.assert_array_equal(x, SPACE.sample(256, method="lhs", seed=5))
    assert SPACE.nominal() == pytest.approx({"s": 1.0, "p": 7e6, "f": 1.0}, rel=1e-12)
    with pytest.raises(ValueError, match="names and marginals"):
        InputSpace(("a",), ())


def test_the_jacobian_with_a_correlation_is_the_transforms_derivative():
    """``dx/dz`` with the correlated space against central differences of
    :meth:`from_standard_normal` itself (step 1e-5 in ``z``: truncation 1e-10 relative,
    round-off 1e-11 of ``x`` over the step, so 1e-6 holds with room): every entry,
    the off-diagonal ones that the correlation creates included."""
    z = np.random.default_rng(4).uniform(-2.0, 2.0, (5, 3))
    jac = SPACE.jacobian(z)
    h = 1e-5
    for k in range(3):
        step = np.zeros(3)
        step[k] = h
        column = (SPACE.from_standard_normal(z + step)
                  - SPACE.from_standard_normal(z - step)) / (2 * h)
        np.testing.assert_allclose(jac[:, :, k], column, rtol=1e-6,
                                   atol=1e-9 * np.abs(column).max())
    assert np.abs(jac[:, 0, 1]).max() == 0 and np.abs(jac[:, 1, 0]).min() > 0  # L lower
