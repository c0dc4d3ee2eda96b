"""State blocks joined to the structure (fem.feedback) against hand-derived systems."""

import numpy as np
import torch

from fem.feedback import Feedback, closed_loop
from fem.matrices import Matrices

T = lambda a: torch.as_tensor(np.asarray(a, dtype=float))[None]  # noqa: E731


def _one_mass(m=2.0, c=0.3, k=5.0, a=1.5, kappa=0.8, d0=0.4):
    """``m x'' + c x' + k x = kappa z + d0 x``, ``z' = -a z + x``: one mass, one block
    state."""
    mats = Matrices(T([[m]]), T([[c]]), T([[k]]))
    block = Feedback(G=T([[1.0]]), S_q=T([[1.0]]), S_v=T([[0.0]]), A=T([[-a]]), B=T([[1.0]]),
                     C=T([[kappa]]), D=T([[d0]]))
    return mats, block, (m, c, k, a, kappa, d0)


def test_the_closed_loop_poles_are_the_roots_of_the_hand_polynomial():
    """Eliminating ``z = x / (s + a)``: ``(m s^2 + c s + k - d0)(s + a) - kappa = 0``;
    the eigenvalues of the 3 x 3 state matrix are its roots (round-off of a 3 x 3
    eigen-solution, 1e-12 relative)."""
    mats, block, (m, c, k, a, kappa, d0) = _one_mass()
    got = np.sort_complex(torch.linalg.eigvals(closed_loop(mats, block))[0].numpy())
    want = np.sort_complex(np.roots(np.polymul([m, c, k - d0], [1.0, a]) - [0, 0, 0, kappa]))
    np.testing.assert_allclose(got, want, rtol=1e-12)


def test_the_transfer_is_the_blocks_own():
    """``H(s) = C (s I - A)^-1 B + D = kappa / (s + a) + d0`` at complex points."""
    _, block, (_, _, _, a, kappa, d0) = _one_mass()
    s = torch.tensor([[0.5j, 2.0 + 1.0j, -0.3 + 4.0j]], dtype=torch.complex128)
    np.testing.assert_allclose(block.transfer(s)[0, :, 0, 0].numpy(),
                               kappa / (s[0].numpy() + a) + d0, rtol=1e-14)


def test_a_block_in_a_basis_is_the_projected_one():
    """Two masses on springs, the block on the first: in the basis of both unit vectors
    swapped the poles are the same (a basis change leaves them), and with the
    block's coupling zeroed they are the structure's own."""
    M, C, K = np.diag([1.0, 2.0]), np.array([[0.2, -0.1], [-0.1, 0.3]]), \
        np.array([[3.0, -1.0], [-1.0, 2.0]])
    mats = Matrices(T(M), T(C), T(K))
    block = Feedback(G=T([[1.0], [0.0]]), S_q=T([[0.0, 1.0]]), S_v=T([[0.5, 0.0]]),
                     A=T([[-2.0]]), B=T([[1.0]]), C=T([[1.5]]), D=T([[0.7]]))
    P = torch.as_tensor(np.array([[0.0, 1.0], [1.0, 0.0]]))
    swapped = Matrices(*(P.T @ X @ P for X in (mats.M, mats.C, mats.K)))
    a = np.sort_complex(torch.linalg.eigvals(closed_loop(mats, block))[0].numpy())
    b = np.sort_complex(torch.linalg.eigvals(closed_loop(swapped, block.project(P)))[0].numpy())
    np.testing.assert_allclose(a, b, rtol=1e-12)
    off = Feedback(block.G * 0, block.S_q, block.S_v, block.A, block.B, block.C, block.D)
    values = np.sort_complex(torch.linalg.eigvals(closed_loop(mats, off))[0].numpy())
    A_s = np.block([[np.zeros((2, 2)), np.eye(2)],
                    [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    want = np.sort_complex(np.concatenate([np.linalg.eigvals(A_s), [-2.0]]))
    np.testing.assert_allclose(values, want, rtol=1e-12)
