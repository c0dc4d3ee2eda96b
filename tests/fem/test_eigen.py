import numpy as np
import pytest
import torch

from fem.assembly import Loads, Properties, assemble, element_system
from fem.eigen import ReducedBasis, conjugate_partner, eigenvalues, state_matrix
from fem.mesh import Mesh, Segment
from fem.modes import stationary_modes
from fem.stability import rigid_mask
from fem.terms import ALL_TERMS
from fem.validation import references
from tests.oracle import loop_assemble, loop_eigenvalues

from .beams import random_mesh, random_state


def test_batched_eigenvalues_match_scipy_loop(rng):
    mesh = random_mesh(rng, 4)
    props, loads, members = random_state(rng, mesh, batch=3)
    values = eigenvalues(assemble(mesh, props, loads, zeta=0.01)).numpy()
    for b, (pr, ld) in enumerate(members):
        ref = loop_eigenvalues(*loop_assemble(mesh, pr, ld, set(ALL_TERMS), zeta=0.01))
        # compare as sets: sort both by (real, imag) after rounding ties away
        got = np.sort_complex(values[b])
        want = np.sort_complex(ref)
        # both are LAPACK geev of the same matrix assembled two ways (1e-10 apart); the
        # near-defective rigid block scatters by up to sqrt(eps ||A||), ~1e-8 ||A||: atol
        np.testing.assert_allclose(got, want, rtol=1e-7, atol=1e-8 * np.abs(want).max())


def test_eigenvectors_solve_the_state_problem(rng):
    mesh = random_mesh(rng, 3)
    props, loads, _ = random_state(rng, mesh, batch=2)
    m = assemble(mesh, props, loads)
    values, vectors = eigenvalues(m, vectors=True)
    A = state_matrix(m).to(torch.complex128)
    residual = A @ vectors - vectors * values[:, None, :]
    # a backward-stable eigen-solver leaves residuals of a few eps ||A|| ||v||; 1e-9 is
    # far above that and far below any wrong eigenpair
    assert float(residual.abs().max()) < 1e-9 * float(A.abs().max())


def test_free_free_frequencies():
    exact = np.array(references()["free_free"]["values"])
    mesh = Mesh((Segment(1.0, 30, 1.0, 1.0),), p=5)
    omega2, Phi = stationary_modes(*(lambda m: (m.M, m.K))(
        assemble(mesh, Properties.of_mesh(mesh), terms={"M_T", "K_E"})))
    # 30 elements of p = 5: the discretisation error of mode 4 is below 1e-9 (h^8 rate)
    np.testing.assert_allclose(np.sqrt(omega2[0, 2:6].numpy()), exact, rtol=1e-7)
    M = assemble(mesh, Properties.of_mesh(mesh), terms={"M_T"}).M
    torch.testing.assert_close(Phi.transpose(-1, -2) @ M @ Phi,
                               torch.eye(mesh.ndof, dtype=torch.float64).expand_as(M),
                               rtol=0, atol=1e-10)  # Cholesky-based: a few eps cond(M)


def test_rigid_modes_under_thrust_scatter_but_stay_near_zero():
    """Spec section 4: four near-defective eigenvalues at zero, O(1e-2..1e-1) in lambda*."""
    mesh = Mesh((Segment(1.0, 40, 1.0, 1.0),), p=3)
    Q = 5 * np.pi**2
    P = torch.as_tensor(Q * mesh.x_quad)[None]
    values = eigenvalues(assemble(mesh, Properties.of_mesh(mesh),
                                  Loads(thrust=Q, axial_force=P))).numpy()[0]
    rigid = rigid_mask(values, mesh.n_rigid)
    assert np.abs(values[rigid]).max() < 0.2
    assert np.abs(values[~rigid]).min() > 10


def vehicle_like(batch: int, rng: np.random.Generator):
    """Paper-like free-free beam: 56 elements, thrust, speed, nose drag, damping."""
    mesh = Mesh((Segment(0.4, 1, 5e8, 100.0, 10.0), Segment(1.6, 2, 8e9, 500.0, 500.0),
                 Segment(36.0, 50, 1.36e10, 546.0, 532.0), Segment(2.0, 3, 1.36e10, 546.0, 532.0)),
                p=3)
    c = torch.as_tensor(rng.uniform(50, 900, batch))
    ft = torch.as_tensor(rng.uniform(4e6, 6e6, batch))
    x = torch.as_tensor(mesh.x_quad)[None]
    loads = Loads(speed=c, acceleration=ft / 2.15e4, dynamic_pressure=0.5 * 0.5 * c**2,
                  thrust=ft, nose_force=ft * 0.02,
                  axial_force=ft[:, None, None] * (0.02 + 0.98 * x / mesh.length),
                  normal_force_slope=torch.where(x < 2.0, 2 * np.pi * 1.4**2 / 2.0, 0.0)
                  .expand(batch, -1, -1))
    return mesh, Properties.of_mesh(mesh, batch), loads


def lowest_elastic_errors(reduced: np.ndarray, full: np.ndarray, n_rigid: int, count: int = 6):
    """Indices of the ``count`` lowest elastic eigenvalues with Im >= 0 of each
    member and the full-model eigenvalue nearest each: two `batch x count` arrays."""
    picks, nearest = [], []
    for b in range(full.shape[0]):
        rigid = rigid_mask(reduced[b], n_rigid)
        js = [j for j in np.argsort(np.abs(reduced[b]), kind="stable")
              if not rigid[j] and reduced[b, j].imag >= 0][:count]
        picks.append(js)
        nearest.append([full[b][np.argmin(np.abs(full[b] - reduced[b, j]))] for j in js])
    return np.array(picks), np.array(nearest)


def test_reduced_basis_error_estimate_and_correction(rng):
    """The estimate is the leading Schur-complement term; what it leaves out (the
    off-diagonal coupling among truncated modes, second-order terms) is a small share
    of it for these loads, so it must land within 25 % of the true error of the plain
    reduced eigenvalues, and applying it must leave at most 25 % of that error, for
    the six lowest elastic eigenvalues; the plain error must fall as k grows."""
    mesh, props, loads = vehicle_like(6, rng)
    system = element_system(mesh, props, loads, zeta=0.004)
    full = eigenvalues(system.matrices()).numpy()
    stationary = assemble(mesh, Properties.of_mesh(mesh), terms={"M_T", "M_R", "K_E"})
    worst = []
    for k in (12, 24, 36):
        solution = ReducedBasis.stationary(stationary.M, stationary.K, k).solve(system, count=6)
        plain, corrected = solution.values.numpy(), solution.corrected.numpy()
        estimate = solution.error.numpy()
        picks, nearest = lowest_elastic_errors(plain, full, mesh.n_rigid)
        rows = np.arange(full.shape[0])[:, None]
        actual = np.abs(plain[rows, picks] - nearest) / np.abs(nearest)
        after = np.abs(corrected[rows, picks] - nearest) / np.abs(nearest)
        # docs/model.md: the estimate lands within 4 % of the true error on such beams;
        # 25 % leaves room for other random beams without admitting a wrong estimate
        np.testing.assert_allclose(estimate[rows, picks], actual, rtol=0.25)
        assert np.all(after <= 0.25 * actual)  # it removes >= 96 % measured; 75 % required
        worst.append(actual.max())
    assert worst[0] > worst[1] > worst[2]


def test_conjugate_partner_finds_each_pair_and_leaves_the_rest():
    values = torch.tensor([[0.0, 1 - 2j, 1 + 2j, -3.0, 3.0, 2 - 4j, 4 - 2j, 4 + 2j, 2 + 4j,
                            7 - 1j]])
    # equal moduli put 2 -/+ 4j around 4 -/+ 2j; 7 - 1j has lost its partner
    assert conjugate_partner(values).tolist() == [[0, 2, 1, 3, 4, 8, 7, 6, 5, -1]]


def test_reduced_basis_rejects_bad_k(rng):
    mesh = random_mesh(rng, 3)
    m = assemble(mesh, Properties.of_mesh(mesh), terms={"M_T", "K_E"})
    with pytest.raises(ValueError, match="k: expected"):
        ReducedBasis.stationary(m.M, m.K, 0)
