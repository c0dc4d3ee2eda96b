"""State-space eigen-analysis, batched, with an optional reduced modal basis.

``M d'' + C d' + K d = 0`` becomes ``X' = A X`` with ``X = [d, d']`` and
``A = [[0, I], [-M^-1 K, -M^-1 C]]`` (eqs 55-57); eigenvalues ``lambda = sigma + i omega``.
Shapes: ``M, C, K`` are `batch x ndof x ndof`; state quantities `batch x 2 ndof`.
"""

from dataclasses import dataclass

import torch

from fem.assembly import DTYPE, Matrices
from fem.errors import NumericalError
from fem.mesh import Mesh


def _cholesky(M: torch.Tensor) -> torch.Tensor:
    L, info = torch.linalg.cholesky_ex(M)
    if bool(torch.any(info != 0)):
        raise NumericalError("mass matrix is not positive definite: check rhoA > 0 and that "
                             "M_T is switched on")
    return L


def stationary_modes(M: torch.Tensor, K: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Undamped modes of ``K phi = omega^2 M phi``, ascending.

    Returns ``omega2`` (`batch x ndof`) and ``Phi`` (`batch x ndof x ndof`), columns
    M-orthonormal (``Phi^T M Phi = I``). Rigid-body modes come first with
    ``omega2 ~ 0`` (of either sign, from round-off).
    """
    L = _cholesky(M)
    Linv_K = torch.linalg.solve_triangular(L, K, upper=False)
    S = torch.linalg.solve_triangular(L, Linv_K.transpose(-1, -2), upper=False)
    omega2, V = torch.linalg.eigh((S + S.transpose(-1, -2)) / 2)
    Phi = torch.linalg.solve_triangular(L.transpose(-1, -2), V, upper=True)
    return omega2, Phi


def first_elastic_frequency(mesh: Mesh, M: torch.Tensor, K_E: torch.Tensor) -> torch.Tensor:
    """First elastic frequency (rad/s) of the undamped stationary beam: `batch`."""
    omega2, _ = stationary_modes(M, K_E)
    return torch.sqrt(omega2[:, mesh.n_rigid])


def state_matrix(m: Matrices) -> torch.Tensor:
    """``A = [[0, I], [-M^-1 K, -M^-1 C]]``: `batch x 2 ndof x 2 ndof` float64."""
    L = _cholesky(m.M)
    n = m.M.shape[-1]
    batch = m.M.shape[0]
    MinvK = torch.cholesky_solve(m.K, L)
    MinvC = torch.cholesky_solve(m.C, L)
    top = torch.cat([torch.zeros(batch, n, n, dtype=DTYPE),
                     torch.eye(n, dtype=DTYPE).expand(batch, n, n)], dim=2)
    return torch.cat([top, torch.cat([-MinvK, -MinvC], dim=2)], dim=1)


def sort_by_modulus(values: torch.Tensor, vectors: torch.Tensor | None = None):
    """Sort eigenvalues (`batch x n` complex) by modulus, ties by imaginary part."""
    key = torch.abs(values) + 1e-12 * torch.abs(values).amax(-1, keepdim=True) * torch.sign(
        values.imag)
    order = torch.argsort(key, dim=-1)
    values = torch.gather(values, -1, order)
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
    if not bool(torch.isfinite(A).all()):
        raise NumericalError("state matrix has non-finite entries")
    if vectors:
        values, vecs = torch.linalg.eig(A)
        return sort_by_modulus(values, vecs)
    return sort_by_modulus(torch.linalg.eigvals(A))


@dataclass(frozen=True)
class ReducedBasis:
    """Projection onto the first ``k`` undamped stationary modes (rigid-body included).

    ``Phi``: `batch x ndof x k` float64, M-orthonormal for the stationary mass matrix.
    The basis is built once per beam and reused for every flight state of that beam.
    """

    Phi: torch.Tensor

    @classmethod
    def stationary(cls, M: torch.Tensor, K_E: torch.Tensor, k: int) -> "ReducedBasis":
        _, Phi = stationary_modes(M, K_E)
        if not 1 <= k <= Phi.shape[-1]:
            raise ValueError(f"k: expected 1..{Phi.shape[-1]}, got {k}")
        return cls(Phi[:, :, :k])

    def project(self, m: Matrices) -> Matrices:
        """``Phi^T X Phi`` for ``X = M, C, K``: each `batch x k x k`."""
        P = self.Phi.expand(m.M.shape[0], -1, -1)
        def proj(X: torch.Tensor) -> torch.Tensor:
            return P.transpose(-1, -2) @ X @ P
        return Matrices(proj(m.M), proj(m.C), proj(m.K))

    def eigenvalues(self, m: Matrices) -> tuple[torch.Tensor, torch.Tensor]:
        """Reduced eigenvalues and their relative error estimates against the full model.

        Returns ``values`` (`batch x 2k` complex128, by modulus) and ``rel_error``
        (`batch x 2k` float64). The estimate is the first-order eigenvalue correction
        ``|r| / |(2 lambda M + C) psi|`` of the full-model residual
        ``r = (lambda^2 M + lambda C + K) psi`` of the lifted eigenvector
        ``psi = Phi y``, both measured in the ``M^-1`` norm, divided by ``|lambda|``.
        """
        reduced = self.project(m)
        values, vecs = eigenvalues(reduced, vectors=True)
        k = self.Phi.shape[-1]
        P = self.Phi.expand(m.M.shape[0], -1, -1).to(torch.complex128)
        psi = P @ vecs[:, :k, :]
        lam = values[:, None, :]
        Mc, Cc, Kc = (X.to(torch.complex128) for X in (m.M, m.C, m.K))
        Mpsi, Cpsi = Mc @ psi, Cc @ psi
        residual = lam**2 * Mpsi + lam * Cpsi + Kc @ psi
        slope = 2 * lam * Mpsi + Cpsi
        L = _cholesky(m.M).to(torch.complex128)
        r = torch.linalg.solve_triangular(L, residual, upper=False).norm(dim=1)
        s = torch.linalg.solve_triangular(L, slope, upper=False).norm(dim=1)
        rel = r / (s * values.abs()).clamp_min(torch.finfo(DTYPE).tiny)
        return values, rel
