"""Karhunen-Loeve expansions (uq.fields) against the exact one of the exponential kernel."""

import numpy as np
import pytest

from uq.fields import correlation, exponential_eigenvalues, karhunen_loeve

L = 40.0


def mesh(n: int) -> tuple[np.ndarray, np.ndarray]:
    edges = np.linspace(0.0, L, n + 1)
    return (edges[1:] + edges[:-1]) / 2, np.diff(edges)


def test_exact_eigenvalues_solve_the_exponential_kernels_equations():
    """The roots give eigenpairs: the exact eigenfunction cos(omega (x - L/2)) of the
    first eigenvalue satisfies the integral equation (checked by fine quadrature)."""
    length = 10.0
    lam = exponential_eigenvalues(length, L, 1)[0]
    c, a = 1 / length, L / 2
    omega = np.sqrt(2 * c / lam - c * c)
    x, w = mesh(20000)
    phi = np.cos(omega * (x - a))
    applied = (correlation("exponential", x[:, None] - x[None, ::50], length)
               * (w * phi)[:, None]).sum(axis=0)
    np.testing.assert_allclose(applied, lam * phi[::50], rtol=1e-6)


def test_nystroem_eigenvalues_converge_to_the_exact_ones_at_second_order():
    exact = exponential_eigenvalues(10.0, L, 8)
    errors = []
    for n in (100, 200, 400):
        kl = karhunen_loeve(*mesh(n), std=1.0, correlation_length=10.0)
        errors.append(np.abs(kl.all_eigenvalues[:8] / exact - 1).max())
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    # midpoint rule on a kernel with a kink on the diagonal: O(h^2)
    assert np.all(rates > 1.9) and errors[-1] < 5e-4


def test_the_retained_share_is_the_analytic_one_for_the_exponential_kernel():
    """The share kept by the truncation against the exact eigenvalues' share of the
    trace (the domain's length): within the discretisation error (2e-5 at 1600
    elements, where the eigenvalues agree to 2e-5 relative)."""
    for length, share in ((10.0, 0.95), (2.0, 0.8), (1e4, 0.95)):
        kl = karhunen_loeve(*mesh(1600), std=0.05, correlation_length=length,
                            variance_share=share)
        exact = exponential_eigenvalues(length, L, kl.terms).sum() / L
        assert kl.retained_share == pytest.approx(exact, abs=5e-5)
        assert kl.retained_share >= share > kl.all_eigenvalues[:kl.terms - 1].sum() / L


def test_a_correlation_far_longer_than_the_domain_is_one_constant_term():
    kl = karhunen_loeve(*mesh(56), std=0.05, correlation_length=1e4)
    assert kl.terms == 1 and kl.retained_share > 0.998
    field = kl.field(np.array([1.0]))
    np.testing.assert_allclose(field, 0.05, rtol=2e-3)  # constant, of the log-field's std


def test_the_full_expansion_reproduces_the_covariance_and_the_signs_are_fixed():
    x, w = mesh(60)
    for kernel in ("exponential", "squared_exponential"):
        kl = karhunen_loeve(x, w, std=0.1, correlation_length=5.0, kernel=kernel,
                            variance_share=1.0)
        C = 0.01 * correlation(kernel, x[:, None] - x[None, :], 5.0)
        got = 0.01 * (kl.modes * kl.eigenvalues) @ kl.modes.T
        np.testing.assert_allclose(got, C, atol=1e-12)
        # every mode has a positive inner product with the ramp 1 + x / L
        assert np.all((w * (1 + x / L)) @ kl.modes > 0)
    with pytest.raises(ValueError, match="kernel: expected exponential"):
        correlation("matern", x, 1.0)
