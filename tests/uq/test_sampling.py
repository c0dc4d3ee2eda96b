import numpy as np
import pytest
from pydantic import TypeAdapter
from scipy import stats

from uq.distributions import Distribution, check_correlation
from uq.sampling import unit_design
from uq.space import InputSpace


def marginal(**kw):
    return TypeAdapter(Distribution).validate_python(kw)


def test_lognormal_has_the_stated_mean_and_std():
    d = marginal(dist="lognormal", mean=7.0e6, std=2.45e5).frozen()
    # closed-form moments of scipy's lognorm: round-off only
    assert d.mean() == pytest.approx(7.0e6, rel=1e-12)
    assert d.std() == pytest.approx(2.45e5, rel=1e-12)


def test_truncnormal_stays_in_bounds_and_uniform_moments():
    t = marginal(dist="truncnormal", mean=1.0, std=0.1, low=0.7, high=1.3).frozen()
    x = t.ppf(np.linspace(1e-9, 1 - 1e-9, 1001))
    assert x.min() >= 0.7 and x.max() <= 1.3
    u = marginal(dist="uniform", low=0.8, high=1.2).frozen()
    # closed-form moments (pytest's default 1e-6 relative: round-off far below)
    assert u.mean() == pytest.approx(1.0) and u.var() == pytest.approx(0.4**2 / 12)


@pytest.mark.parametrize("method", ["mc", "lhs", "sobol"])
def test_designs_are_reproducible_and_in_the_cube(method):
    a = unit_design(method, 64, 5, seed=7)
    b = unit_design(method, 64, 5, seed=7)
    np.testing.assert_array_equal(a, b)
    assert a.shape == (64, 5) and np.all((a > 0) & (a < 1))
    assert not np.array_equal(a, unit_design(method, 64, 5, seed=8))


def test_latin_hypercube_is_stratified():
    u = unit_design("lhs", 50, 3, seed=1)
    for j in range(3):
        assert sorted(np.floor(u[:, j] * 50).astype(int)) == list(range(50))


def test_normal_sample_moments_within_estimator_error():
    """Mean and std of an LHS sample of N(1, 0.05): errors far below the MC standard
    error 0.05/sqrt(n) (stratification), and certainly within 4 of them."""
    n = 512
    space = InputSpace(("a",), (marginal(dist="normal", mean=1.0, std=0.05),))
    x = space.from_unit(unit_design("lhs", n, 1, seed=2026))[:, 0]
    assert abs(x.mean() - 1.0) < 4 * 0.05 / np.sqrt(n)
    assert abs(x.std(ddof=1) - 0.05) < 4 * 0.05 / np.sqrt(2 * (n - 1))


def test_gaussian_copula_gives_the_correlation():
    R = np.array([[1.0, 0.6], [0.6, 1.0]])
    n = 20000
    u = unit_design("mc", n, 2, seed=3)
    x = InputSpace(("a", "b"), (marginal(dist="normal", mean=0, std=1),
                                 marginal(dist="normal", mean=5, std=2)), R).from_unit(u)
    r = np.corrcoef(x.T)[0, 1]
    # the sample correlation's std is (1 - r^2)/sqrt(n) ~ 0.0045
    assert r == pytest.approx(0.6, abs=4 * (1 - 0.36) / np.sqrt(n))
    # a correct marginal fails this Kolmogorov-Smirnov test with probability 1e-3
    assert stats.kstest(x[:, 1], stats.norm(5, 2).cdf).pvalue > 1e-3


@pytest.mark.parametrize(("matrix", "message"), [
    ([[1, 0.9, 0.9], [0.9, 1, -0.9], [0.9, -0.9, 1]], "not positive definite"),
    ([[1, 0.2], [0.3, 1]], "symmetric"),
    ([[2, 0], [0, 1]], "diagonal"),
    ([[1, 0]], "expected a 2 x 2 matrix"),
])
def test_bad_correlation_matrices(matrix, message):
    names = ["a", "b", "c"][: len(matrix[0]) if len(matrix) > 1 else 2]
    with pytest.raises(ValueError, match=message):
        check_correlation(matrix, names)
