"""The loop in modal form at flight states: ``L(s)`` as a sum over the structure's poles.

The structure's part of the loop ``L(s) = -F(s) A(s) K_y P(s)`` (:mod:`fem.flight.loop.
margins`) comes from its modal form, one eigen-decomposition per state
(:func:`residues`): ``P(s) = sum_i r_i / (s - lambda_i)``, so a frequency response at
hundreds of frequencies costs a few products per state (:meth:`Residues.on_axis`).
The poles are named by the coordinates' kind where the plant names them
(:func:`pole_kinds`), and the bending modes' poles picked by modulus
(:func:`bending_poles`).
"""

import functools
from dataclasses import dataclass

import numpy as np
import torch

from fem.eigen import state_matrix
from fem.flight.loop.parts import LoopParts
from fem.matrices import Matrices
from fem.modes import cholesky

N_BENDING = 4  # bending modes whose margins are reported


N_SLOSH = 4  # slosh modes whose margins are reported (at most)


GRID = np.geomspace(0.05, 600.0, 700)  # rad/s, the base frequency grid


@dataclass(frozen=True)
class Residues:
    """The loop in modal form at a batch of states: ``L(s) = -F(s) A(s) sum_c W_c(s)
    sum_i (r0_ic + s^2 r2_ic) / (s - lambda_i)`` (``poles``: `batch x 2n`; ``r0, r2``:
    `batch x 2n x 2`, one column per sensor, complex) with the law's weights ``W``
    (:meth:`LoopParts.weights`), and the loop parts for ``F``, ``A`` and ``W``."""

    poles: torch.Tensor
    r0: torch.Tensor
    r2: torch.Tensor
    parts: LoopParts
    kinds: np.ndarray | None = None  # batch x 2n: each pole's coordinates' kind, or None
    # (omega, the structure's sum there): a grid whose response is kept (:meth:`with_axis`)
    axis: tuple | None = None

    def __call__(self, s: torch.Tensor, rows: torch.Tensor | None = None) -> torch.Tensor:
        """``L(s)`` at points ``s`` (`batch x m` complex; ``rows``: which states, by
        default all in order). The modal sum as ``s S_1 + S_2 + sum_i c_i / (s -
        lambda_i)`` (:meth:`_partial`): one reciprocal per point and pole, shared by
        both sensors, and a matrix product (:func:`_pole_sum`)."""
        return self._loop(s, rows, lambda poles, c: _pole_sum(s, poles, c))

    def on_axis(self, omega: torch.Tensor, rows: torch.Tensor | None = None) -> torch.Tensor:
        """``L(i omega)`` at real frequencies ``omega`` (`batch x m`, rad/s): the frequency
        response, with the modal sum's reciprocals from ``Re(s - lambda_i) = -Re
        lambda_i`` (:func:`_pole_sum` ``on_axis``)."""
        s = torch.complex(torch.zeros_like(omega), omega)
        if rows is None and self.axis is not None and self.axis[0].shape == omega.shape \
                and torch.equal(self.axis[0], omega):  # the kept grid: the law's part only
            return self._loop(s, rows, None, self.axis[1])
        return self._loop(s, rows, lambda poles, c: _pole_sum(s, poles, c, on_axis=True))

    def with_axis(self, omega: torch.Tensor) -> "Residues":
        """The same loop with the structure's part on the frequency grid ``omega``
        (`batch x m`) kept: a law's response there is its weights, filters and actuator
        times it (``m x 2`` complex per state kept: 16 bytes each)."""
        s = torch.complex(torch.zeros_like(omega), omega)
        structure = self._structure(s, None, lambda p, c: _pole_sum(s, p, c, on_axis=True))
        return self._sharing(self.parts, (omega, structure))

    def _structure(self, s: torch.Tensor, rows: torch.Tensor | None, pole_sum) -> torch.Tensor:
        """The structure's part ``s S_1 + S_2 + sum_i c_i / (s - lambda_i)`` at ``s``
        (`batch x m x 2`) of the states ``rows`` (all by default)."""
        idx = slice(None) if rows is None else rows
        poles, (s1, s2, c) = self.poles[idx], (x[idx] for x in self._partial)
        return s[..., None] * s1[:, None] + s2[:, None] + pole_sum(poles, c)

    def _sharing(self, parts: LoopParts, axis: tuple | None) -> "Residues":
        """The same modal form with ``parts`` and ``axis``, its pole sums shared."""
        out = Residues(self.poles, self.r0, self.r2, parts, self.kinds, axis)
        out.__dict__["_partial"] = self._partial
        return out

    def _loop(self, s: torch.Tensor, rows: torch.Tensor | None, pole_sum,
              structure: torch.Tensor | None = None) -> torch.Tensor:
        if structure is None:
            structure = self._structure(s, rows, pole_sum)
        parts = self.parts if rows is None else self.parts.rows(rows)
        return -parts.chain(s) * parts.actuator(s) * (parts.weights(s) * structure).sum(-1)

    def with_parts(self, parts: LoopParts) -> "Residues":
        """The same plant's modal form with another law's ``parts`` (its gains, filters,
        actuator and delay: the residues are the plant's, ``W``, ``F`` and ``A`` the
        law's); the sums over the poles are shared, not formed again."""
        return self._sharing(parts, self.axis)

    def rows(self, rows: torch.Tensor) -> "Residues":
        """The loop of the states ``rows`` (`k` indices, repeats allowed)."""
        kinds = None if self.kinds is None else self.kinds[rows.numpy()]
        return Residues(self.poles[rows], self.r0[rows], self.r2[rows],
                        self.parts.rows(rows), kinds)

    @functools.cached_property
    def _partial(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """``S_1 = sum_i r2_i``, ``S_2 = sum_i lambda_i r2_i`` (`batch x 2`) and ``c_i =
        r0_i + lambda_i^2 r2_i`` (`batch x 2n x 2`): ``(r0 + s^2 r2) / (s - lambda) = s r2
        + lambda r2 + (r0 + lambda^2 r2) / (s - lambda)``, summed over the poles."""
        p = self.poles[..., None]
        return self.r2.sum(1), (p * self.r2).sum(1), self.r0 + p * p * self.r2


BLOCK_ELEMENTS = 2**19  # points x poles of a modal sum at once: temporaries of 4 MB


SMALL = 2**12  # points x poles per state below which one complex product is quicker


def _pole_sum(s: torch.Tensor, poles: torch.Tensor, c: torch.Tensor,
              on_axis: bool = False) -> torch.Tensor:
    """``sum_i c_i / (s - lambda_i)`` (`batch x m x 2`) at points ``s`` (`batch x m`),
    poles `batch x 2n`, ``c`` `batch x 2n x 2` (``on_axis``: ``s`` on the imaginary
    axis, its real parts not read). Many points per state (a frequency grid): in
    blocks of states, the reciprocals as ``(x - i y) / (x^2 + y^2)`` laid out pole by
    pole (`2n x m` per state: the rows ``x / d`` and ``y / d``), and the sum as one real
    product by ``[[Re c, Im c], [Im c, -Re c]]`` (`4 x 2n`): a complex reciprocal and
    a complex product of the grid's shapes took four times as long. A few points per
    state (the bisections): one complex product, which the real one's per-matrix cost
    would exceed."""
    if s.shape[1] * poles.shape[1] < SMALL:  # a few points per state (the bisections)
        return torch.reciprocal(s[..., None] - poles[:, None, :]) @ c
    batch, m, k = s.shape[0], s.shape[1], poles.shape[1]
    cr, ci = c.real, c.imag
    c_real = torch.cat([torch.cat([cr, ci], dim=2), torch.cat([ci, -cr], dim=2)], dim=1)
    c_real = c_real.transpose(1, 2).contiguous()  # batch x 4 x 2n: c as a real product
    out = torch.empty(batch, m, c.shape[-1], dtype=torch.complex128)
    step = max(1, BLOCK_ELEMENTS // (m * k))
    for a in range(0, batch, step):
        b = slice(a, a + step)
        g = torch.empty(s[b].shape[0], 2 * k, m, dtype=torch.float64)
        x = -poles[b].real[:, :, None] if on_axis else \
            s[b].real[:, None, :] - poles[b].real[:, :, None]  # block x 2n x (1 or m)
        y = torch.sub(s[b].imag[:, None, :], poles[b].imag[:, :, None], out=g[:, k:])
        d = y * y
        d += x * x
        torch.div(x, d, out=g[:, :k])
        y.div_(d)
        r = c_real[b] @ g  # block x 4 x m: the sum's real parts, then its imaginary
        out[b] = torch.complex(r[:, :2], r[:, 2:]).transpose(1, 2)
    return out


def bending_poles(poles: np.ndarray, count: int, kinds: np.ndarray | None = None,
                  kind: str = "bending") -> np.ndarray:
    """Per state the columns of the first ``count`` bending modes' open-loop poles with
    ``Im > 0``: past the four rigid-body ones, by modulus (`batch x count` int, -1 where
    a state has fewer); where the plant names its poles (``kinds``, `batch x 2n`), those
    of ``kind`` by modulus."""
    by_modulus = np.argsort(np.abs(poles), axis=1, kind="stable")
    if kinds is None:
        by_modulus = by_modulus[:, 4:]
    out = np.full((poles.shape[0], count), -1)
    for i, order in enumerate(by_modulus):
        keep = poles[i, order].imag > 0
        if kinds is not None:
            keep &= kinds[i, order] == kind
        upper = order[keep][:count]
        out[i, : upper.size] = upper
    return out


def taken(poles: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """``poles`` at ``cols`` (from :func:`bending_poles`), NaN where a column is -1."""
    # NaN in both parts: a complex np.nan is nan + 0j, whose imaginary part (a
    # frequency) would read as 0 where a vehicle has fewer modes than asked for
    return np.where(cols >= 0, np.take_along_axis(poles, np.maximum(cols, 0), axis=1),
                    complex(np.nan, np.nan))


def mode_terms(r: Residues, n_bending: int = N_BENDING) -> tuple[np.ndarray, np.ndarray]:
    """Each bending mode's own term of ``L`` at its own frequency: the open-loop
    frequencies ``omega_j`` (`batch x n_bending`, rad/s) and ``-F A (r0_j + s^2 r2_j) /
    (s - lambda_j)`` at ``s = i omega_j`` (complex, same shape): the mode's peak gain and
    phase without the rest of the loop (what a sensor at a node of its slope removes)."""
    poles = r.poles.numpy()
    cols = bending_poles(poles, n_bending)
    lam = taken(poles, cols)
    w = np.abs(lam.imag)
    s = torch.as_tensor(1j * w)
    loop = (-r.parts.chain(s) * r.parts.actuator(s)).numpy()
    weights = r.parts.weights(s).numpy()  # batch x n_bending x 2
    r0, r2 = (np.stack([taken(x.numpy()[..., c], cols) for c in range(2)], axis=-1)
              for x in (r.r0, r.r2))
    term = (weights * (r0 + ((1j * w) ** 2)[..., None] * r2)).sum(-1)
    return w, loop * term / (1j * w - lam)


DEFECTIVE = 1e10  # condition number of the eigenvectors above which a state is regularised


NUDGE = 1e-4  # a free coordinate's nudged poles, relative to the grid's lowest frequency


def _modal(m: Matrices) -> tuple[torch.Tensor, torch.Tensor]:
    """Poles and eigenvectors of the structure's state matrix. A coordinate with no
    stiffness and no damping (a data book's drift, its pitch where ``mu_alpha = 0``)
    makes a Jordan block at the origin, which has no modal form: in such a state a
    zero diagonal stiffness becomes ``(NUDGE GRID[0])^2`` (poles at ``+-5e-6 i`` rad/s),
    which changes ``L`` on the margins' grid by at most ``NUDGE^2 = 1e-8`` of itself, and
    the residues are those of that neighbouring diagonalisable plant."""
    poles, V = torch.linalg.eig(state_matrix(m))
    bad = torch.linalg.cond(V) > DEFECTIVE
    if bool(bad.any()):
        K = m.K.clone()
        scale = K[bad].abs().amax(dim=(-1, -2), keepdim=True)
        diag = torch.diagonal(K[bad], dim1=-2, dim2=-1)
        free = diag.abs() <= 1e-14 * scale[..., 0]
        nudged = K[bad] + torch.diag_embed(free * (NUDGE * GRID[0]) ** 2)
        K[bad] = nudged
        p2, V2 = torch.linalg.eig(state_matrix(Matrices(m.M, m.C, K)))
        poles, V = torch.where(bad[:, None], p2, poles), torch.where(bad[:, None, None], V2, V)
    return poles, V


def residues(m: Matrices, parts: LoopParts) -> Residues:
    """The structure's modal form and the loop's residues at every state."""
    cplx = torch.complex128
    poles, V = _modal(m)
    forces = torch.cholesky_solve(parts.G, cholesky(m.M))  # M^-1 [b, h]: batch x n x 2
    B = torch.cat([torch.zeros_like(forces), forces], dim=1).to(cplx)
    right = torch.linalg.solve(V, B)  # batch x 2n x 2
    out = torch.cat([parts.S_q, parts.S_v], dim=2).to(cplx)  # batch x 2 x 2n
    left = (out @ V).transpose(1, 2)  # each sensor's reading of each mode: batch x 2n x 2
    kinds = None
    if parts.coordinates is not None:  # the plant names its coordinates
        kinds = pole_kinds(m, poles.numpy(), V, parts.coordinates)
    return Residues(poles, left * right[:, :, :1], left * right[:, :, 1:], parts, kinds)


def pole_kinds(m: Matrices, poles: np.ndarray, V: torch.Tensor,
               coordinates: tuple[str, ...]) -> np.ndarray:
    """Each pole's kind (`batch x 2n`): the kind of coordinates holding the largest share
    of its eigenvector's kinetic energy ``Re(conj(v) M v)`` (the coordinates' units do
    not matter: a data book's unit-mass modes and a tank's slosh mass in metres alike);
    a mesh's own dofs (``structure``) name its poles by modulus, the four lowest
    ``rigid`` and the rest ``bending``."""
    n = m.M.shape[-1]
    v = V[:, :n]
    energy = (v.conj() * (m.M.to(v.dtype) @ v)).real.numpy()  # batch x n x 2n
    names = np.asarray(coordinates)
    groups = sorted(set(coordinates))
    totals = np.stack([energy[:, names == g].sum(axis=1) for g in groups], axis=-1)
    kinds = np.asarray(groups, dtype=object)[totals.argmax(axis=-1)]
    if "structure" in groups:
        for i in range(kinds.shape[0]):
            cols = np.flatnonzero(kinds[i] == "structure")
            cols = cols[np.argsort(np.abs(poles[i, cols]), kind="stable")]
            kinds[i, cols[:4]], kinds[i, cols[4:]] = "rigid", "bending"
    return kinds.astype(str)
