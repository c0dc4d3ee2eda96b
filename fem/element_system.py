"""A batch's ``M, C, K`` as element matrices before assembly.

:class:`ElementSystem` is scattered into global matrices, projected onto a modal basis
element by element (never forming the `ndof x ndof` matrices), read as its diagonal in
a basis, or applied to vectors.
"""

from dataclasses import dataclass
from functools import cached_property

import torch

from fem.matrices import BLOCK_STATES, DTYPE, Matrices
from fem.mesh import Mesh


@dataclass(frozen=True)
class ElementSystem:
    """``M, C, K`` of a batch as element matrices, before assembly.

    ``blocks``: ``{"M", "C", "K"}`` -> `batch x n_elem x n_local x n_local` (absent:
    zero). The end follower forces are entries of the end elements' ``K`` blocks. The
    same system can be scattered into global matrices, projected onto a basis, or
    applied to vectors element by element.
    """

    mesh: Mesh
    batch: int
    blocks: dict[str, torch.Tensor]

    def rows(self, start: int, stop: int) -> "ElementSystem":
        """Batch members ``start:stop`` (views of the element matrices)."""
        return ElementSystem(self.mesh, min(stop, self.batch) - start,
                             {name: block[start:stop] for name, block in self.blocks.items()})

    @cached_property
    def stacked(self) -> torch.Tensor:
        """``M, C, K`` element matrices stacked: `3 x batch x n_elem x n_local x n_local`."""
        shape = (self.batch, self.mesh.n_elem, self.mesh.n_local, self.mesh.n_local)
        return torch.stack([self.blocks[n] if n in self.blocks else torch.zeros(shape, dtype=DTYPE)
                            for n in "MCK"])

    def matrices(self) -> Matrices:
        """Global matrices, constrained dofs left out: each `batch x ndof x ndof`."""
        n = self.mesh.ndof
        keep, index = (torch.as_tensor(a) for a in self.mesh.scatter_index)
        values = self.stacked.reshape(3 * self.batch, -1)[:, keep]
        out = torch.zeros(3 * self.batch, n * n, dtype=DTYPE).index_add_(1, index, values)
        return Matrices(*out.reshape(3, self.batch, n, n))

    def _local(self, basis: torch.Tensor) -> torch.Tensor:
        """Gather a basis at each element's local dofs.

        ``basis``: `[batch x] ndof x k`; returns `[batch x] n_elem x n_local x k`,
        zero at constrained dofs.
        """
        mesh = self.mesh
        full = torch.zeros(*basis.shape[:-2], mesh.n_dof_full, basis.shape[-1],
                           dtype=basis.dtype)
        full[..., torch.as_tensor(mesh.free), :] = basis
        return full[..., torch.as_tensor(mesh.element_dofs), :]

    def project(self, basis: torch.Tensor) -> Matrices:
        """``Phi^T X Phi`` element by element: each `batch x k x k`.

        ``basis``: `ndof x k` (shared) or `batch x ndof x k`.
        """
        basis = torch.as_tensor(basis, dtype=DTYPE)
        local = self._local(basis)
        k = basis.shape[-1]
        if basis.ndim == 3:
            right = torch.einsum("xbeij,bejl->xbeil", self.stacked, local)
            return Matrices(*torch.einsum("beik,xbeil->xbkl", local, right))
        # a shared basis: X_e Phi_e, then one product with Phi_e^T summed over elements,
        # in blocks of states so that X_e Phi_e stays small (a few MB; one block for all
        # would be 3 batch n_elem n_local k doubles, paged in afresh on every call)
        flat = local.reshape(-1, k).T
        out = torch.empty(3, self.batch, k, k, dtype=DTYPE)
        for start in range(0, self.batch, BLOCK_STATES // 4):
            rows = slice(start, start + BLOCK_STATES // 4)
            right = torch.einsum("xbeij,ejl->xbeil", self.stacked[:, rows], local)
            out[:, rows] = (flat @ right.reshape(-1, flat.shape[1], k)).reshape(3, -1, k, k)
        return Matrices(*out)

    def diagonal(self, basis: torch.Tensor) -> Matrices:
        """Diagonals of ``Psi^T X Psi``: each `batch x k` (``basis`` as in :meth:`project`)."""
        basis = torch.as_tensor(basis, dtype=DTYPE)
        local = self._local(basis)
        if basis.ndim == 3:
            right = torch.einsum("xbeij,bejk->xbeik", self.stacked, local)
            out = (right * local).sum(dim=(2, 3))
        else:  # one matrix product: (3 batch) x (n_elem n_local^2) @ (.. x k)
            pairs = (local[:, :, None, :] * local[:, None, :, :]).reshape(-1, basis.shape[-1])
            out = (self.stacked.reshape(3 * self.batch, -1) @ pairs).reshape(3, self.batch, -1)
        return Matrices(*out)

    def pencil(self, basis: torch.Tensor, y: torch.Tensor, z: torch.Tensor,
               test: torch.Tensor, *, transpose: bool = False) -> torch.Tensor:
        """Apply the quadratic pencil element by element, one ``z`` per column.

        ``test^T P(z) basis y`` with ``P(z) = z^2 M + z C + K`` (or ``P(z)^T``), one
        ``z`` per column of ``y``: `batch x n x m` complex128.

        ``basis``: `ndof x k` and ``test``: `ndof x n` (shared by the batch); ``y``:
        `batch x k x m` complex; ``z``: `batch x m` complex. ``[z^2 y, z y, y]`` are
        taken to the elements together and contracted with ``[M C K]`` side by side, in
        real arithmetic; no `ndof x ndof` matrix is formed.
        """
        batch, m = z.shape
        n_elem, n_local = self.mesh.n_elem, self.mesh.n_local
        E = self.stacked.transpose(-1, -2) if transpose else self.stacked
        # [M C K] interleaved by column: batch x n_elem x n_local x (n_local 3)
        E = E.permute(1, 2, 3, 4, 0).reshape(batch, n_elem, n_local, 3 * n_local)
        zc = z[:, None, :]
        Y = torch.stack([zc * zc * y, zc * y, y], dim=2)           # batch x k x 3 x m
        Y = torch.view_as_real(Y).reshape(batch, y.shape[1], 6 * m)
        local_basis = self._local(basis).reshape(n_elem * n_local, -1)
        U = (local_basis @ Y).reshape(batch, n_elem, 3 * n_local, 2 * m)
        w = (E @ U).reshape(batch, n_elem * n_local, 2 * m)
        dofs = torch.zeros(batch, self.mesh.ndof + 1, 2 * m, dtype=DTYPE)  # + a dump row
        dofs = dofs.index_add_(1, torch.as_tensor(self.mesh.reduced_dofs), w)[:, :-1]
        return torch.view_as_complex((test.T @ dofs).reshape(batch, -1, m, 2))
