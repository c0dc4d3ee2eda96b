"""State blocks coupled to the structure: actuators, filters, controllers.

The structure ``M q'' + C q' + K q = f`` (`batch x ndof`, or a reduced basis' `k`) is
joined by a linear block with its own states ``z`` (`n_z`) that reads the structure's
outputs ``y = S_q q + S_v q'`` (`n_y`: sensors) and acts on it through force shapes
``G`` (`ndof x n_u`, e.g. a gimbal's thrust and the nozzle's inertia)::

    z' = A z + B y,        f = G u,        u = C z + D y.

The closed loop is one first-order system in ``X = [q, q', z]`` (:func:`closed_loop`)::

    A_cl = [[0,                    I,                    0          ],
            [M^-1 (G D S_q - K),   M^-1 (G D S_v - C),   M^-1 G C   ],
            [B S_q,                B S_v,                A          ]]

whose eigenvalues are the closed-loop poles; the same eigen-analysis, tracking and
onset search read them as they read the open loop's. Eliminating ``z`` gives the
structure's nonlinear pencil ``P(s) - G H(s) (S_q + s S_v)`` with the block's transfer
``H(s) = C (s I - A)^-1 B + D`` (:meth:`Feedback.transfer`). A reduced basis ``Phi``
carries the block by projection (:meth:`Feedback.project`): ``Phi^T G``, ``S Phi``.
Shapes: every matrix with a leading `batch`.
"""

from dataclasses import dataclass

import torch

from fem.matrices import DTYPE, Matrices
from fem.modes import cholesky


@dataclass(frozen=True)
class Feedback:
    """A linear block and its coupling to the structure (module docstring).

    ``G``: `batch x n x n_u`; ``S_q``, ``S_v``: `batch x n_y x n`; ``A``: `batch x n_z
    x n_z`; ``B``: `batch x n_z x n_y`; ``C``: `batch x n_u x n_z`; ``D``: `batch x n_u x
    n_y`; float64. ``n`` the structure's dofs (or retained modes).
    """

    G: torch.Tensor
    S_q: torch.Tensor
    S_v: torch.Tensor
    A: torch.Tensor
    B: torch.Tensor
    C: torch.Tensor
    D: torch.Tensor

    @property
    def n_z(self) -> int:
        """The block's states."""
        return int(self.A.shape[-1])

    def project(self, Phi: torch.Tensor) -> "Feedback":
        """The block in the basis ``Phi`` (`n x k`, or `batch x n x k`).

        ``Phi^T G``, ``S Phi``; the block's own matrices unchanged.
        """
        return Feedback(Phi.transpose(-1, -2) @ self.G, self.S_q @ Phi, self.S_v @ Phi,
                        self.A, self.B, self.C, self.D)

    def transfer(self, s: torch.Tensor) -> torch.Tensor:
        """``H(s) = C (s I - A)^-1 B + D`` at points ``s`` (`batch x m` complex).

        Returns `batch x m x n_u x n_y` complex128.
        """
        cplx = torch.complex128
        eye = torch.eye(self.n_z, dtype=cplx)
        pencil = s[..., None, None] * eye - self.A[:, None].to(cplx)
        B = self.B[:, None].to(cplx).expand(-1, s.shape[1], -1, -1)
        return self.C[:, None].to(cplx) @ torch.linalg.solve(pencil, B) + self.D[:, None]


def closed_loop(m: Matrices, block: Feedback) -> torch.Tensor:
    """The closed loop's state matrix ``A_cl`` (module docstring).

    Returns `batch x (2 n + n_z) x (2 n + n_z)` float64.
    """
    batch, n = m.M.shape[0], m.M.shape[-1]
    nz = block.n_z
    GD = block.G @ block.D  # batch x n x n_y
    stiffness = m.K - GD @ block.S_q
    damping = m.C - GD @ block.S_v
    A = torch.zeros(batch, 2 * n + nz, 2 * n + nz, dtype=DTYPE)
    A[:, :n, n : 2 * n] = torch.eye(n, dtype=DTYPE)
    rhs = torch.cat([stiffness, damping, -(block.G @ block.C)], dim=2)
    A[:, n : 2 * n, :] = torch.cholesky_solve(rhs, cholesky(m.M)).neg_()
    A[:, 2 * n :, :n] = block.B @ block.S_q
    A[:, 2 * n :, n : 2 * n] = block.B @ block.S_v
    A[:, 2 * n :, 2 * n :] = block.A
    return A
