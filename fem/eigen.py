"""State-space eigen-analysis, batched, with an optional reduced modal basis.

``M d'' + C d' + K d = 0`` becomes ``X' = A X`` with ``X = [d, d']`` and
``A = [[0, I], [-M^-1 K, -M^-1 C]]`` (eqs 55-57); eigenvalues ``lambda = sigma + i omega``.
Shapes: ``M, C, K`` are `batch x ndof x ndof`; state quantities `batch x 2 ndof`.
"""

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Protocol

import torch

from fem.assembly import Properties, assemble
from fem.element_system import ElementSystem
from fem.matrices import BLOCK_STATES, DTYPE, Matrices
from fem.mesh import Mesh
from fem.modes import cholesky, stationary_modes
from fem.terms import ALL_TERMS
from lvstab.errors import NumericalError


def state_matrix(m: Matrices) -> torch.Tensor:
    """``A = [[0, I], [-M^-1 K, -M^-1 C]]``: `batch x 2 ndof x 2 ndof` float64."""
    batch, n = m.M.shape[0], m.M.shape[-1]
    A = torch.empty(batch, 2 * n, 2 * n, dtype=DTYPE)
    A[:, :n, :n] = 0.0
    A[:, :n, n:] = torch.eye(n, dtype=DTYPE)
    A[:, n:, :] = torch.cholesky_solve(torch.cat([m.K, m.C], dim=2), cholesky(m.M)).neg_()
    return A


def sort_by_modulus(values: torch.Tensor, vectors: torch.Tensor | None = None
                    ) -> torch.Tensor | tuple[torch.Tensor, torch.Tensor]:
    """Sort eigenvalues (`batch x n` complex) by modulus.

    Equal moduli (conjugates) are ordered by imaginary part, negative first.
    """
    by_imag = torch.argsort(values.imag, dim=-1, stable=True)
    values = torch.gather(values, -1, by_imag)
    by_modulus = torch.argsort(values.abs(), dim=-1, stable=True)
    order = torch.gather(by_imag, -1, by_modulus)
    values = torch.gather(values, -1, by_modulus)
    if vectors is None:
        return values
    index = order[:, None, :].expand(-1, vectors.shape[1], -1)
    return values, torch.gather(vectors, -1, index)


def eigenvalues(m: Matrices, *, vectors: bool = False
                ) -> torch.Tensor | tuple[torch.Tensor, torch.Tensor]:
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


def conjugate_partner(values: torch.Tensor, reach: int = 3) -> torch.Tensor:
    """Index of each eigenvalue's complex conjugate: `batch x n` int64.

    ``values``: `batch x n`, sorted by modulus, so conjugates are at most ``reach``
    places apart. Real ones point to themselves; -1 where none is found.
    """
    n = values.shape[-1]
    index = torch.arange(n)
    partner = torch.where(values.imag == 0, index, -1).expand_as(values).clone()
    for offset in (o for step in range(1, reach + 1) for o in (step, -step)):
        other = (index + offset).clamp(0, n - 1)
        match = (values[:, other] == values.conj()) & (partner < 0)
        partner = torch.where(match, other, partner)
    return partner


@dataclass(frozen=True)
class ReducedSolution:
    """Eigen-solution in a reduced basis.

    ``values``: `batch x 2k` complex128, the plain Galerkin eigenvalues by modulus;
    ``corrected``: the same with the lowest elastic ones (see :meth:`ReducedBasis.solve`)
    replaced by ``values + delta``, the leading modal-truncation correction;
    ``error``: `batch x 2k` float64, the estimate ``|delta| / |lambda|`` of the plain
    values' relative error where it was computed, NaN elsewhere.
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

    @classmethod
    def of_beam(cls, mesh: Mesh, props: Properties, k: int,
                terms: Iterable[str] = ALL_TERMS) -> "ReducedBasis":
        """The first ``k`` modes of the beam of ``props``' first member at rest.

        The pencil is the mass terms among ``terms`` and ``K_E``.
        """
        first = Properties(props.EI[:1], props.rhoA[:1], props.rhoI[:1])
        masses = [name for name in ("M_T", "M_R") if name in set(terms)]
        at_rest = assemble(mesh, first, terms={*masses, "K_E"})
        return cls.stationary(at_rest.M, at_rest.K, k)

    @property
    def k(self) -> int:
        """The number of retained modes."""
        return int(self.Phi.shape[-1])

    def solve(self, system: ElementSystem, *, count: int | None = None) -> ReducedSolution:
        """Eigenvalues of ``system`` in this basis, with the truncation correction.

        With ``P(lambda) = lambda^2 M + lambda C + K``, reduced right and left
        eigenvectors ``y, yl`` of ``lambda``, residuals ``r = Psi^T P Phi y`` and
        ``s = Psi^T P^H Phi yl`` over the truncated modes ``Psi`` and
        ``D = diag(Psi^T P(lambda) Psi)``, the leading Schur-complement correction is
        ``delta = (s^H D^-1 r) / (yl^H (2 lambda M_r + C_r) y)``. After the ``2 n_rigid``
        rigid-body eigenvalues, it is computed for the ``count`` (default ``k / 2``)
        lowest by modulus with ``Im >= 0`` (one per conjugate pair, real ones each on
        their own) and carried over to their conjugates; ``y`` and ``yl`` come from one
        step of inverse iteration on the `k x k` pencil at the reduced eigenvalue. No
        `ndof x ndof` matrix is formed.
        """
        skip = 2 * system.mesh.n_rigid
        reduced = system.project(self.Phi)
        values = sort_by_modulus(torch.linalg.eigvals(state_matrix(reduced)))
        # after the rigid-body ones, the lowest `count` with Im >= 0 (real ones included)
        rank = (values.imag < 0).to(torch.int8)
        rank[:, :skip] = 2
        count = min(self.k // 2 if count is None else count, int((rank == 0).sum(1).min()))
        pick = torch.argsort(rank, dim=1, stable=True)[:, :count]
        lam = torch.gather(values, 1, pick)
        # in blocks of states: every temporary stays a few MB (cache-resident, not paged)
        blocks = []
        for a in range(0, system.batch, BLOCK_STATES):
            rows = slice(a, a + BLOCK_STATES)
            part = Matrices(reduced.M[rows], reduced.C[rows], reduced.K[rows])
            blocks.append(self._correction(system.rows(a, a + BLOCK_STATES), part, lam[rows]))
        delta = torch.zeros_like(values).scatter_(1, pick, torch.cat(blocks))
        done = torch.zeros(values.shape, dtype=torch.bool).scatter_(1, pick, True)
        # ... and their conjugates (wherever they are: a pair may straddle the rigid cut)
        partner = conjugate_partner(values)
        mirrored = ~done & (partner >= 0) & torch.gather(done, 1, partner.clamp(min=0))
        partner = partner.clamp(min=0)
        delta = torch.where(mirrored, torch.gather(delta, 1, partner).conj(), delta)
        # NaN where the estimate was not computed (or failed: an exactly singular pencil)
        error = torch.where(done | mirrored, delta.abs() / values.abs(), torch.nan)
        corrected = values + torch.where(torch.isfinite(delta), delta, 0)
        return ReducedSolution(values, corrected, error)

    def _correction(self, system: ElementSystem, reduced: Matrices,
                    lam: torch.Tensor) -> torch.Tensor:
        """The correction ``delta`` (`batch x m`) for reduced eigenvalues ``lam`` (`batch x m`).

        Not finite where the pencil at ``lam`` is exactly singular.
        """
        cplx = torch.complex128
        batch, m = lam.shape
        k = self.k
        # P_r(lam) = [lam^2, lam, 1] . [M_r, C_r, K_r]: batch x m x k x k
        powers = torch.stack([lam * lam, lam, torch.ones_like(lam)], dim=2)
        stacked = torch.stack([reduced.M, reduced.C, reduced.K], dim=1).reshape(batch, 3, k * k)
        pencils = torch.complex(powers.real @ stacked, powers.imag @ stacked)
        pencils = pencils.reshape(batch, m, k, k)
        LU, pivots, _ = torch.linalg.lu_factor_ex(pencils)
        # a start vector with no symmetry, so as not to be orthogonal to a structured mode
        start = torch.linspace(1.0, 2.0, k, dtype=DTYPE).to(cplx)[:, None].expand(batch, m, k, 1)
        y = torch.linalg.lu_solve(LU, pivots, start)[..., 0].transpose(1, 2)   # batch x k x m
        yl = torch.linalg.lu_solve(LU, pivots, start, adjoint=True)[..., 0].transpose(1, 2)
        y, yl = (v / v.abs().amax(1, keepdim=True) for v in (y, yl))
        r = system.pencil(self.Phi, y, lam, self.complement)
        s = system.pencil(self.Phi, yl, lam.conj(), self.complement, transpose=True)
        d = system.diagonal(self.complement)
        z = lam[:, None, :]
        D = z * (z * d.M[:, :, None] + d.C[:, :, None]) + d.K[:, :, None]  # batch x n x m
        slope = (2 * lam * (yl.conj() * (reduced.M.to(cplx) @ y)).sum(1)
                 + (yl.conj() * (reduced.C.to(cplx) @ y)).sum(1))
        return (s.conj() * r / D).sum(1) / slope


class Coupling(Protocol):
    """How a batch's matrices couple the basis ``Phi`` with its complement ``Psi``.

    ``residuals(rows, y, yl, z)``: ``Psi^T P(z) Phi y`` with ``P(z) = z^2 M + z C + K``
    of batch members ``rows`` (`n`), ``y``: `n x k` complex, ``z``: `n` complex, and
    ``Psi^T P(conj z)^T Phi yl`` (the left vectors' residual): `n x (ndof - k)` complex
    each. ``diagonal(rows)``: the diagonals of ``Psi^T X Psi``, each `n x (ndof - k)`.
    """

    def residuals(self, rows: torch.Tensor, y: torch.Tensor, yl: torch.Tensor,
                  z: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The right and left residuals of ``rows``: `n x (ndof - k)` complex each."""

    def diagonal(self, rows: torch.Tensor) -> Matrices:
        """The diagonals of ``Psi^T X Psi`` for ``X`` in ``M, C, K``."""


def _inverse_vectors(M: torch.Tensor, C: torch.Tensor, K: torch.Tensor, lam: torch.Tensor
                     ) -> tuple[torch.Tensor, torch.Tensor]:
    """Right and left null vectors of ``lam^2 M + lam C + K`` by one inverse iteration.

    ``M, C, K``: `n x k x k`, ``lam``: `n`; returns `n x k` complex each, largest
    entry 1.
    """
    z = lam[:, None, None]
    pencils = z * (z * M.to(lam.dtype) + C.to(lam.dtype)) + K.to(lam.dtype)
    LU, pivots, _ = torch.linalg.lu_factor_ex(pencils)
    k = M.shape[-1]
    # a start vector with no symmetry, so as not to be orthogonal to a structured mode
    start = torch.linspace(1.0, 2.0, k, dtype=DTYPE).to(lam.dtype)[:, None].expand(lam.shape[0],
                                                                                 k, 1)
    y = torch.linalg.lu_solve(LU, pivots, start)[..., 0]
    yl = torch.linalg.lu_solve(LU, pivots, start, adjoint=True)[..., 0]
    return tuple(v / v.abs().amax(1, keepdim=True) for v in (y, yl))


def near_axis_correction(reduced: Matrices, coupling: Coupling, values: torch.Tensor, *,
                         n_rigid: int, band: float) -> ReducedSolution:
    """Reduced eigenvalues with the truncation correction of those near the imaginary axis.

    ``values`` (`batch x 2k`, sorted by modulus) are the plain Galerkin eigenvalues of
    ``reduced``. After the ``2 n_rigid`` nearest zero, every eigenvalue with
    ``Re lambda > -band |lambda|`` and ``Im >= 0`` gets the leading Schur-complement
    correction of :meth:`ReducedBasis.solve` (its conjugate the conjugate one): those
    are the only ones whose stability a correction of relative size below ``band``
    could change. Returns plain, corrected and the estimate ``|delta| / |lambda|``
    (NaN where not computed).
    """
    cplx = torch.complex128
    skip = 2 * n_rigid
    pick = (values.real > -band * values.abs()) & (values.imag >= 0)
    pick[:, :skip] = False
    rows, cols = torch.nonzero(pick, as_tuple=True)
    delta = torch.zeros_like(values)
    if rows.numel():
        lam = values[rows, cols]
        M, C, K = (X[rows] for X in (reduced.M, reduced.C, reduced.K))
        y, yl = _inverse_vectors(M, C, K, lam)
        r, s = coupling.residuals(rows, y, yl, lam)
        d = coupling.diagonal(rows)
        z = lam[:, None]
        D = z * (z * d.M + d.C) + d.K
        slope = (2 * lam * (yl.conj() * (M.to(cplx) @ y[..., None])[..., 0]).sum(1)
                 + (yl.conj() * (C.to(cplx) @ y[..., None])[..., 0]).sum(1))
        delta[rows, cols] = (s.conj() * r / D).sum(1) / slope
    done = torch.zeros(values.shape, dtype=torch.bool)
    done[rows, cols] = True
    partner = conjugate_partner(values)
    mirrored = ~done & (partner >= 0) & torch.gather(done, 1, partner.clamp(min=0))
    delta = torch.where(mirrored, torch.gather(delta, 1, partner.clamp(min=0)).conj(), delta)
    error = torch.where(done | mirrored, delta.abs() / values.abs(), torch.nan)
    corrected = values + torch.where(torch.isfinite(delta), delta, 0)
    return ReducedSolution(values, corrected, error)
