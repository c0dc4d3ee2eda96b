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
    if not bool(torch.isfinite(A).all()):
        raise NumericalError("state matrix has non-finite entries")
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
