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


def edges_of(n: int) -> np.ndarray:
    return np.linspace(0.0, L, n + 1)


def test_element_integrals_keep_the_eigenvalues_at_a_correlation_near_the_element_size():
    """56 elements of 0.71 m and a 1 m exponential correlation: the kernel at the
    centres puts the first eight eigenvalues 4-5 % high; integrated over the elements
    (Galerkin, exact on the diagonal's kink) the first is 2e-4 low and the eighth
    1.4e-2, and they converge from below at second order (Galerkin eigenvalues are
    lower bounds)."""
    exact = exponential_eigenvalues(1.0, L, 8)
    centres = karhunen_loeve(*mesh(56), std=1.0, correlation_length=1.0)
    assert np.all(centres.all_eigenvalues[:8] / exact - 1 > 0.04)
    errors = []
    for n in (56, 112, 224):
        kl = karhunen_loeve(*mesh(n), std=1.0, correlation_length=1.0, edges=edges_of(n))
        err = kl.all_eigenvalues[:8] / exact - 1
        assert np.all(err < 1e-12)  # from below
        errors.append(np.abs(err).max())
    assert errors[0] < 1.5e-2
    assert exact[0] - karhunen_loeve(*mesh(56), std=1.0, correlation_length=1.0,
                                     edges=edges_of(56)).all_eigenvalues[0] < 5e-4 * exact[0]
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(rates > 1.8)


def test_the_cell_covariance_is_the_double_integral_of_the_kernel():
    """Both kernels: each ``B_ij`` against a fine midpoint double integral (4000 points
    per cell pair: error ~1e-7 relative on the smooth blocks, ~1e-4 on the exponential
    kernel's diagonal, whose exact form the code uses)."""
    from uq.fields import cell_covariance

    e = np.array([0.0, 0.5, 1.3, 2.0])
    for kernel, rtol in (("exponential", 5e-4), ("squared_exponential", 1e-6)):
        B = cell_covariance(e, kernel, 0.8)
        for i in range(3):
            for j in range(3):
                x = np.linspace(e[i], e[i + 1], 2001)[:-1] + (e[i + 1] - e[i]) / 4000
                y = np.linspace(e[j], e[j + 1], 2001)[:-1] + (e[j + 1] - e[j]) / 4000
                fine = correlation(kernel, x[:, None] - y[None], 0.8).mean() \
                    * (e[i + 1] - e[i]) * (e[j + 1] - e[j])
                assert B[i, j] == pytest.approx(fine, rel=rtol), (kernel, i, j)


def test_renormalised_fields_have_the_stated_pointwise_variance():
    """A truncated expansion keeps about its variance share at each point (less at the
    ends); renormalised, every point's variance is ``std^2``: in the formula exactly
    and in 20000 realisations to Monte Carlo error (the sample variance's standard
    error is ``sqrt(2 / N)`` of it: 1 %; 5 of it allowed at every one of 56 points)."""
    x, w = mesh(56)
    kl = karhunen_loeve(x, w, std=0.1, correlation_length=1.0, edges=edges_of(56))
    assert kl.retained_pointwise.min() < 0.93 and kl.retained_pointwise.max() < 1.0
    from dataclasses import replace

    full = replace(kl, renormalised=True)
    np.testing.assert_allclose(full.pointwise_variance(), 0.01, rtol=1e-12)
    xi = np.random.default_rng(4).standard_normal((20000, kl.terms))
    np.testing.assert_allclose(full.field(xi).var(axis=0), 0.01, rtol=5 * np.sqrt(2 / 20000))
    np.testing.assert_allclose(kl.field(xi).var(axis=0), 0.01 * kl.retained_pointwise,
                               rtol=5 * np.sqrt(2 / 20000))


def test_squared_exponential_eigenvalues_against_a_fine_grid_and_openturns():
    """``exp(-d^2 / (2 l^2))`` (the OpenTURNS convention): the first eight eigenvalues
    on 200 cells, at the centres and integrated over the cells, against the kernel
    written here and solved on 3000 midpoints (its midpoint error is O(h^2): 2e-6 at
    h = 0.013) and against OpenTURNS' P1 expansion of its
    ``SquaredExponential`` on the same 200 cells. The coarse expansions' own error is
    the midpoint rule's on the modes, about ``h^2 k^2 / 24`` (``k`` the mode's
    wavenumber): 3e-5 for the first, 1.3e-3 for the eighth at h = 0.2, so 2e-3 for all
    three. A length scale off by sqrt(2) moves the eigenvalues by tens of percent."""
    import openturns as ot

    length, n = 6.0, 200
    from scipy.linalg import eigh

    m = 3000
    xf = (np.arange(m) + 0.5) * L / m
    fine = eigh(np.exp(-((xf[:, None] - xf[None, :]) ** 2) / (2 * length**2)) * (L / m),
                eigvals_only=True, subset_by_index=[m - 8, m - 1])[::-1]
    x, w = mesh(n)
    edges = np.linspace(0.0, L, n + 1)
    for cells in (None, edges):
        kl = karhunen_loeve(x, w, std=1.0, correlation_length=length,
                            kernel="squared_exponential", edges=cells)
        np.testing.assert_allclose(kl.all_eigenvalues[:8], fine, rtol=2e-3)
    algo = ot.KarhunenLoeveP1Algorithm(ot.IntervalMesher([n]).build(ot.Interval(0.0, L)),
                                       ot.SquaredExponential([length], [1.0]), 1e-10)
    algo.run()
    np.testing.assert_allclose(np.array(algo.getResult().getEigenvalues())[:8], fine,
                               rtol=2e-3)
