"""State-space eigen-analysis, batched, with an optional reduced modal basis.

``M d'' + C d' + K d = 0`` becomes ``X' = A X`` with ``X = [d, d']`` and
``A = [[0, I], [-M^-1 K, -M^-1 C]]`` (eqs 55-57); eigenvalues ``lambda = sigma + i omega``.
Shapes: ``M, C, K`` are `batch x ndof x ndof`; state quantities `batch x 2 ndof`.
"""

from dataclasses import dataclass

import torch

from fem.assembly import DTYPE, Matrices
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
class ReducedBasis:
    """Projection onto the first ``k`` undamped stationary modes (rigid-body included).

    ``Phi``: `batch x ndof x k` float64, M-orthonormal for the stationary mass matrix;
    ``complement``: the remaining stationary modes, `batch x ndof x (ndof - k)`, used only
    by the error estimate. The basis is built once per beam and reused for every flight
    state of that beam (a batch of size 1 broadcasts over the flight states).
    """

    Phi: torch.Tensor
    complement: torch.Tensor

    @classmethod
    def stationary(cls, M: torch.Tensor, K_E: torch.Tensor, k: int) -> "ReducedBasis":
        _, modes = stationary_modes(M, K_E)
        if not 1 <= k < modes.shape[-1]:
            raise ValueError(f"k: expected 1..{modes.shape[-1] - 1}, got {k}")
        return cls(modes[:, :, :k], modes[:, :, k:])

    @property
    def k(self) -> int:
        return int(self.Phi.shape[-1])

    def project(self, m: Matrices) -> Matrices:
        """``Phi^T X Phi`` for ``X = M, C, K``: each `batch x k x k`."""
        P = self.Phi.expand(m.M.shape[0], -1, -1)

        def proj(X: torch.Tensor) -> torch.Tensor:
            return P.transpose(-1, -2) @ X @ P

        return Matrices(proj(m.M), proj(m.C), proj(m.K))

    def eigenvalues(self, m: Matrices, *, estimate: bool = True
                    ) -> tuple[torch.Tensor, torch.Tensor | None]:
        """Reduced eigenvalues (`batch x 2k` complex128, by modulus) and error estimates.

        The estimate (`batch x 2k` float64, relative to ``|lambda|``) is the leading
        Schur-complement correction from the truncated stationary modes ``Psi``:
        ``delta lambda ~ (s^H Psi) D^-1 (Psi^T r) / (yl^H P'(lambda) y)``, with
        ``P(lambda) = lambda^2 M + lambda C + K``, right and left residuals
        ``r = P Phi y`` and ``s = P^H Phi yl`` of the lifted reduced eigenvectors, and
        ``D = diag(Psi^T P(lambda) Psi)``.
        """
        reduced = self.project(m)
        A = state_matrix(reduced)
        values, right = torch.linalg.eig(A)
        values, right = sort_by_modulus(values, right)
        if not estimate:
            return values, None
        k, batch = self.k, m.M.shape[0]
        left = torch.linalg.inv(right).conj().transpose(-1, -2)  # columns: left state vectors
        cplx = torch.complex128
        Mr = reduced.M.to(cplx)
        y = right[:, :k, :]
        yl = torch.linalg.solve(Mr, left[:, k:, :])  # quadratic left vectors (see docs)
        Phi = self.Phi.expand(batch, -1, -1).to(cplx)
        Psi = self.complement.expand(batch, -1, -1).to(cplx)
        lam = values[:, None, :]
        Mc, Cc, Kc = (X.to(cplx) for X in (m.M, m.C, m.K))
        u, ul = Phi @ y, Phi @ yl
        r = lam**2 * (Mc @ u) + lam * (Cc @ u) + Kc @ u
        s = lam.conj()**2 * (Mc @ ul) + lam.conj() * (Cc.transpose(-1, -2) @ ul) \
            + Kc.transpose(-1, -2) @ ul
        def diag(X: torch.Tensor) -> torch.Tensor:
            return torch.einsum("bnj,bnm,bmj->bj", Psi, X, Psi)[:, :, None]
        D = lam**2 * diag(Mc) + lam * diag(Cc) + diag(Kc)
        coupling = ((Psi.transpose(-1, -2) @ s).conj() * (Psi.transpose(-1, -2) @ r) / D).sum(1)
        slope = (2 * values * (yl.conj() * (Mr @ y)).sum(1)
                 + (yl.conj() * (reduced.C.to(cplx) @ y)).sum(1))
        tiny = torch.finfo(DTYPE).tiny
        rel = (coupling / slope).abs() / values.abs().clamp_min(tiny)
        return values, rel
