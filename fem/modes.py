"""Undamped stationary modes ``K phi = omega^2 M phi``, batched (`batch x ndof x ndof`)."""

import torch

from lvstab.errors import NumericalError


def cholesky(M: torch.Tensor) -> torch.Tensor:
    """Lower Cholesky factor of mass matrices (`batch x ndof x ndof`).

    Raises :class:`NumericalError` if one is not positive definite.
    """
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
    L = cholesky(M)
    Linv_K = torch.linalg.solve_triangular(L, K, upper=False)
    S = torch.linalg.solve_triangular(L, Linv_K.transpose(-1, -2), upper=False)
    omega2, V = torch.linalg.eigh((S + S.transpose(-1, -2)) / 2)
    Phi = torch.linalg.solve_triangular(L.transpose(-1, -2), V, upper=True)
    return omega2, Phi


def first_elastic_frequency(M: torch.Tensor, K_E: torch.Tensor, n_rigid: int) -> torch.Tensor:
    """First elastic frequency (rad/s) of the undamped stationary beam: `batch`."""
    omega2, _ = stationary_modes(M, K_E)
    return torch.sqrt(omega2[:, n_rigid])
