"""State-space eigen-analysis, batched, with an optional reduced modal basis.

``M d'' + C d' + K d = 0`` becomes ``X' = A X`` with ``X = [d, d']`` and
``A = [[0, I], [-M^-1 K, -M^-1 C]]`` (eqs 55-57); eigenvalues ``lambda = sigma + i omega``.
Shapes: ``M, C, K`` are `batch x ndof x ndof`; state quantities `batch x 2 ndof`.
"""

from dataclasses import dataclass

import torch

from fem.assembly import DTYPE, ElementSystem, Matrices
from fem.errors import NumericalError
from fem.modes import cholesky, stationary_modes


def state_matrix(m: Matrices) -> torch.Tensor:
    """``A = [[0, I], [-M^-1 K, -M^-1 C]]``: `batch x 2 ndof x 2 ndof` float64."""
    batch, n = m.M.shape[0], m.M.shape[-1]
    A = torch.empty(batch, 2 * n, 2 * n, dtype=DTYPE)
    A[:, :n, :n] = 0.0
    A[:, :n, n:] = torch.eye(n, dtype=DTYPE)
    A[:, n:, :] = torch.cholesky_solve(torch.cat([m.K, m.C], dim=2), cholesky(m.M)).neg_()
    return A


def sort_by_modulus(values: torch.Tensor, vectors: torch.Tensor | None = None):
    """Sort eigenvalues (`batch x n` complex) by modulus; equal moduli (conjugates) by
    imaginary part, negative first."""
    by_imag = torch.argsort(values.imag, dim=-1, stable=True)
    values = torch.gather(values, -1, by_imag)
    by_modulus = torch.argsort(values.abs(), dim=-1, stable=True)
    order = torch.gather(by_imag, -1, by_modulus)
    values = torch.gather(values, -1, by_modulus)
    if vectors is None:
        return values
    index = order[:, None, :].expand(-1, vectors.shape[1], -1)
    return values, torch.gather(vectors, -1, index)


def eigenvalues(m: Matrices, *, vectors: bool = False):
    """State-space eigenvalues (`batch x 2 ndof` complex128), sorted by modulus.

    With ``vectors=True`` also the right eigenvectors (`batch x 2 ndof x 2 ndof`
    complex128, columns, unit 2-norm); the first ``ndof`` rows are the displacements.
    """
    A = state_matrix(m)
    if not bool(torch.isfinite(A.sum())):  # any NaN or inf entry makes the sum non-finite
        raise NumericalError("state matrix has non-finite entries: check the loads and "
                             "properties for NaN or overflow")
    if vectors:
        values, vecs = torch.linalg.eig(A)
        return sort_by_modulus(values, vecs)
    return sort_by_modulus(torch.linalg.eigvals(A))


@dataclass(frozen=True)
class ReducedSolution:
    """Eigen-solution in a reduced basis.

    ``values``: `batch x 2k` complex128, the plain Galerkin eigenvalues by modulus;
    ``corrected``: the same with the ``count`` lowest replaced by ``values + delta``,
    the leading modal-truncation correction; ``error``: `batch x count`, the estimate
    ``|delta| / |lambda|`` of the plain values' relative error (NaN where the reduced
    eigenvalue is zero).
    """

    values: torch.Tensor
    corrected: torch.Tensor
    error: torch.Tensor


@dataclass(frozen=True)
class ReducedBasis:
    """Projection onto the first ``k`` undamped stationary modes (rigid-body included).

    ``Phi``: `ndof x k` float64, M-orthonormal for the stationary mass matrix;
    ``complement``: the remaining stationary modes, `ndof x (ndof - k)`, used by the
    correction. Built once per beam, shared by every flight state of that beam.
    """

    Phi: torch.Tensor
    complement: torch.Tensor

    @classmethod
    def stationary(cls, M: torch.Tensor, K_E: torch.Tensor, k: int) -> "ReducedBasis":
        """From one beam's mass and elastic stiffness (`ndof x ndof` or `1 x ndof x ndof`)."""
        M, K_E = M.reshape(-1, *M.shape[-2:])[:1], K_E.reshape(-1, *K_E.shape[-2:])[:1]
        _, modes = stationary_modes(M, K_E)
        if not 1 <= k < modes.shape[-1]:
            raise ValueError(f"k: expected 1..{modes.shape[-1] - 1}, got {k}")
        return cls(modes[0, :, :k], modes[0, :, k:])

    @property
    def k(self) -> int:
        return int(self.Phi.shape[-1])

    def solve(self, system: ElementSystem, *, count: int | None = None) -> ReducedSolution:
        """Eigenvalues of ``system`` in this basis, with the truncation correction.

        With ``P(lambda) = lambda^2 M + lambda C + K``, reduced right and left
        eigenvectors ``y, yl`` of ``lambda``, residuals ``r = P Phi y`` and
        ``s = P^H Phi yl``, and ``D = diag(Psi^T P(lambda) Psi)`` over the truncated modes
        ``Psi``, the leading Schur-complement correction is
        ``delta = (s^H Psi) D^-1 (Psi^T r) / (yl^H (2 lambda M_r + C_r) y)``. It is computed
        for the ``count`` (default ``k``) lowest eigenvalues by modulus, once per
        conjugate pair; no `ndof x ndof` matrix is formed.
        """
        count = self.k if count is None else min(count, 2 * self.k)
        reduced = system.project(self.Phi)
        values, right = torch.linalg.eig(state_matrix(reduced))
        values, right = sort_by_modulus(values, right)
        # one of each conjugate pair among the lowest `count`: Im >= 0 (ties: the first)
        low = values[:, :count]
        partner = torch.argmin((low[:, :, None] - low[:, None, :].conj()).abs(), dim=2)
        index = torch.arange(count).expand_as(partner)
        upper = (low.imag > 0) | ((low.imag == 0) & (partner >= index))
        width = int(upper.sum(1).max())
        pick = torch.argsort((~upper).to(torch.int8), dim=1, stable=True)[:, :width]
        lam = torch.gather(low, 1, pick)
        delta = self._correction(system, reduced, lam, right, pick)
        delta = torch.where(torch.gather(upper, 1, pick), delta, torch.zeros_like(delta))
        full_delta = torch.zeros_like(low).scatter_add_(1, pick, delta)
        full_delta = full_delta + torch.where(
            partner != index, torch.gather(full_delta, 1, partner).conj(), 0)
        corrected = values.clone()
        corrected[:, :count] += full_delta
        return ReducedSolution(values, corrected, full_delta.abs() / low.abs())

    def _correction(self, system: ElementSystem, reduced: Matrices, lam: torch.Tensor,
                    right: torch.Tensor, pick: torch.Tensor) -> torch.Tensor:
        """``delta`` (`batch x m`) for the eigenvalues ``lam`` at columns ``pick``."""
        cplx = torch.complex128
        k = self.k
        cols = pick[:, None, :].expand(-1, right.shape[1], -1)
        vectors = torch.gather(right, 2, cols)
        left_all = torch.linalg.inv(right).conj().transpose(-1, -2)
        left = torch.gather(left_all, 2, cols)
        y = vectors[:, :k]
        yl = torch.linalg.solve(reduced.M.to(cplx), left[:, k:])
        Phi, Psi_T = self.Phi.to(cplx), self.complement.T.to(cplx)
        z = lam[:, None, :]
        Xu = system.apply(Phi @ y)
        Xs = system.apply(Phi @ yl, transpose=True)
        r = Psi_T @ (z**2 * Xu.M + z * Xu.C + Xu.K)
        s = Psi_T @ (z.conj()**2 * Xs.M + z.conj() * Xs.C + Xs.K)
        d = system.diagonal(self.complement)
        D = z**2 * d.M[:, :, None] + z * d.C[:, :, None] + d.K[:, :, None]
        slope = (2 * lam * (yl.conj() * (reduced.M.to(cplx) @ y)).sum(1)
                 + (yl.conj() * (reduced.C.to(cplx) @ y)).sum(1))
        return (s.conj() * r / D).sum(1) / slope
