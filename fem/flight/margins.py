"""Stability margins of the attitude loop at flight states (spec section 12).

The loop is broken at the actuator command ``delta_c``: ``L(s) = -F(s) A(s) K_y
P(s)``, filters and delay ``F``, actuator ``A``, the structure with its sensors
``P(s) = (S_q + s S_v) (s^2 M + s C + K)^-1 (b + s^2 h)`` and the gains ``K_y``,
signed so that the closed loop's characteristic equation is ``1 + L(s) = 0``. The
structure's part comes from its modal form, one eigen-decomposition per state
(:func:`residues`): ``P(s) = sum_i r_i / (s - lambda_i)``, so a frequency response at
hundreds of frequencies costs a few products per state.

Margins, each the factor or rotation at which a closed-loop pole reaches the
imaginary axis (the nominal closed loop being stable, ``closed_loop_stable``):

* rigid body (frequencies below half the first bending frequency): the lower and upper
  gain margins, ``1 / |L|`` at the phase crossovers (``L`` real and negative, zero
  frequency among them where ``L(0)`` is finite) below and above one, in dB (the
  lower one negative: the gain may fall by that much), and the phase margin ``|180 +
  arg L|`` at the gain crossovers (``|L| = 1``);
* each bending mode (the band between the geometric means with its neighbours): its
  peak ``|L|`` in dB; below 0 dB the mode is *gain stabilised* and its margin is
  ``-peak`` dB (the requirement: at least ``bending_gain_db``), otherwise *phase
  stabilised* and its margin is the phase margin at its crossovers in the band (the
  spec calls a peak between -6 and 0 dB phase stabilised; it has no crossover, so
  here it counts as gain stabilised with a margin below the requirement);
* the balanced disk margin (Seiler, Packard and Gahinet 2020): ``alpha = 2 / max |(1 -
  L) / (1 + L)|``, the gain range ``(2 +- alpha) / (2 -+ alpha)`` in dB;
* the delay margin: the smallest pure delay that brings a gain crossover to -180 deg
  (``(180 + arg L) / omega`` there, the lag taken positive).

Crossovers are bracketed on the grid and located on ``L`` itself (:func:`_crossing`).
"""

import functools
import warnings
from dataclasses import dataclass

import numpy as np
import torch

from fem.assembly import Matrices
from fem.eigen import state_matrix
from fem.flight.control import LoopParts
from fem.modes import cholesky
from lvstab.jsonout import plain

N_BENDING = 4  # bending modes whose margins are reported
N_SLOSH = 4  # slosh modes whose margins are reported (at most)
SLOSH_BAND = 0.2  # a slosh mode's band: at least its frequency x exp(+-0.2), +-20 %
GRID = np.geomspace(0.05, 600.0, 700)  # rad/s, the base frequency grid
LOCAL = np.linspace(-6.0, 6.0, 49)  # each bending mode: omega_i exp(zeta_i LOCAL)
BISECTIONS = 40  # steps of a crossing's search at most
CROSSING_TOL = 1e-14  # a crossing's bracket in log omega when found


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
        return self._loop(s, rows, lambda poles, c: _pole_sum(s, poles, c, on_axis=True))

    def _loop(self, s: torch.Tensor, rows: torch.Tensor | None, pole_sum) -> torch.Tensor:
        idx = slice(None) if rows is None else rows
        poles, (s1, s2, c) = self.poles[idx], (x[idx] for x in self._partial)
        structure = s[..., None] * s1[:, None] + s2[:, None] + pole_sum(poles, c)
        parts = self.parts if rows is None else self.parts.rows(rows)
        return -parts.chain(s) * parts.actuator(s) * (parts.weights(s) * structure).sum(-1)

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


def _taken(poles: np.ndarray, cols: np.ndarray) -> np.ndarray:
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
    lam = _taken(poles, cols)
    w = np.abs(lam.imag)
    s = torch.as_tensor(1j * w)
    loop = (-r.parts.chain(s) * r.parts.actuator(s)).numpy()
    weights = r.parts.weights(s).numpy()  # batch x n_bending x 2
    r0, r2 = (np.stack([_taken(x.numpy()[..., c], cols) for c in range(2)], axis=-1)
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


@dataclass(frozen=True)
class StateMargins:
    """Margins at a batch of states (each `batch`; dB and degrees; NaN where there is
    no such crossover: no lower gain margin for a vehicle the loop does not need to
    hold up, no upper one below the bending modes, ...). ``bending_*``: `batch x
    N_BENDING`; ``kind``: ``"gain"`` or ``"phase"``; ``frequency``: the bending modes'
    open-loop frequencies (rad/s)."""

    rigid_gain_margin_low_db: np.ndarray
    rigid_gain_margin_high_db: np.ndarray
    rigid_phase_margin_deg: np.ndarray
    rigid_crossover: np.ndarray
    disk_margin: np.ndarray
    disk_gain_margin_db: np.ndarray
    disk_phase_margin_deg: np.ndarray
    bending_peak_db: np.ndarray
    bending_kind: np.ndarray
    bending_margin: np.ndarray
    bending_frequency: np.ndarray
    open_loop_unstable: np.ndarray
    delay_margin: np.ndarray
    crossovers: tuple = ()  # (state, omega, L) of every gain crossover (|L| = 1)
    # the slosh modes (`batch x n_slosh`; none unless the plant names its coordinates)
    slosh_peak_db: np.ndarray | None = None
    slosh_kind: np.ndarray | None = None
    slosh_margin: np.ndarray | None = None
    slosh_frequency: np.ndarray | None = None


def gain_margins(critical: np.ndarray, owner: np.ndarray | None = None,
                 batch: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """The lower and upper gain margins (dB; NaN where there is none) of a stable loop
    whose gain factors ``critical`` (`1 / |L|` at the phase crossovers) put a pole on
    the axis: the nearest below one and the nearest above. ``owner``: each factor's
    state (`k` ints) among ``batch`` states, whose margins are returned (`batch`
    each); without it, the factors are one state's and the margins numbers."""
    critical = np.asarray(critical, dtype=float)
    single = owner is None
    owner = np.zeros(critical.size, dtype=int) if single else np.asarray(owner)
    below, above = np.full(batch, -np.inf), np.full(batch, np.inf)
    np.maximum.at(below, owner[critical < 1], critical[critical < 1])
    np.minimum.at(above, owner[critical > 1], critical[critical > 1])
    with np.errstate(divide="ignore", invalid="ignore"):  # the log of +-inf: no margin
        low = np.where(np.isfinite(below), 20 * np.log10(below), np.nan)
        high = np.where(np.isfinite(above), 20 * np.log10(above), np.nan)
    return (float(low[0]), float(high[0])) if single else (low, high)


def _wrap(phase_deg: np.ndarray) -> np.ndarray:
    return (phase_deg + 180.0) % 360.0 - 180.0


def _phase_margin(L: np.ndarray) -> np.ndarray:
    """``180 + arg L`` in degrees, wrapped to (-180, 180]: signed, the lag margin if
    positive."""
    return _wrap(180.0 + np.degrees(np.angle(L)))


def _crossing(f, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Where the real function ``f(omega)`` (each entry its own) changes sign in ``[lo,
    hi]``: regula falsi in ``log omega`` with the Illinois rule (an end kept twice in a
    row has its value halved, so that both ends close in), a bisection step where a
    value is not finite, each point at least half the tolerance inside the bracket,
    until each bracket is :data:`CROSSING_TOL` wide in ``log omega`` (what forty
    bisections of the grid's steps reach, in 8-11 steps here) or after
    :data:`BISECTIONS` steps."""
    a, b = np.log(lo), np.log(hi)
    fa, fb = f(lo), f(hi)
    kept = np.zeros(a.shape, dtype=int)  # the end kept by the last step: -1 a, +1 b
    for _ in range(BISECTIONS):
        active = b - a > CROSSING_TOL
        if not active.any():
            break
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            x = b - fb * (b - a) / (fb - fa)
        x = np.where(np.isfinite(x) & active, x, 0.5 * (a + b))
        # at least half the tolerance inside: a change found at one end (its value
        # round-off zero, where the secant lands) closes the bracket from the other side
        x = np.clip(x, a + 0.5 * CROSSING_TOL, b - 0.5 * CROSSING_TOL)
        fx = f(np.exp(x))
        right = np.sign(fx) == np.sign(fa)  # the change lies in [x, b]: a moves
        keep_b, keep_a = active & right, active & ~right
        fa = np.where(keep_b, fx, np.where(keep_a & (kept == -1), 0.5 * fa, fa))
        fb = np.where(keep_a, fx, np.where(keep_b & (kept == 1), 0.5 * fb, fb))
        a, b = np.where(keep_b, x, a), np.where(keep_a, x, b)
        kept = np.where(keep_b, 1, np.where(keep_a, -1, kept))
    return np.exp(0.5 * (a + b))


def _dc_crossing(r: Residues) -> np.ndarray:
    """Per state the gain factor ``1 / |L(0)|`` where ``L(0)`` is finite, real and
    negative (NaN elsewhere): the phase crossover at zero frequency, where a real pole
    passes the origin (a short-period plant's divergence, ``mu_alpha > 0``, below the
    gain ``mu_alpha / mu_c``). A pole at the origin (a beam's free drift, an integrator)
    makes ``L(0)`` infinite and there is none; so does a near one (``|L(0)| > 1e6``)."""
    # at s = 1e-7 i rather than 0: a term of zero residue at a pole at the origin (a
    # data book's unforced drift) is 0 there, not 0 / 0; ``Im L`` is then O(1e-7) of it
    s = torch.full((r.poles.shape[0], 1), 1e-7j, dtype=torch.complex128)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        L0 = r(s).numpy()[:, 0]
        ok = (np.isfinite(L0) & (L0.real < 0) & (np.abs(L0.imag) <= 1e-4 * np.abs(L0))
              & (np.abs(L0) < 1e6))
        return np.where(ok, 1.0 / np.abs(L0), np.nan)


def state_margins(m: Matrices, parts: LoopParts, n_bending: int = N_BENDING,
                  frequency_factors: np.ndarray | None = None) -> StateMargins:
    """The margins of the loop at every state of the batch (module docstring);
    ``frequency_factors`` (`batch x n_bending`) multiply the bending modes' open-loop
    poles (their residues kept: the frequency-uncertainty rule)."""
    r = residues(m, parts)
    batch = r.poles.shape[0]
    poles = r.poles.numpy()
    cols = bending_poles(poles, n_bending + 1, r.kinds)
    if frequency_factors is not None:
        poles = poles.copy()
        for i, j in zip(*np.nonzero(cols[:, :n_bending] >= 0), strict=True):
            col = cols[i, j]
            twin = np.argmin(np.abs(poles[i] - poles[i, col].conj()))  # its conjugate
            poles[i, [col, twin]] *= frequency_factors[i, j]
        r = Residues(torch.as_tensor(poles), r.r0, r.r2, r.parts, r.kinds)
    upper = _taken(poles, cols)
    freq = np.abs(upper.imag)
    zeta = np.clip(-upper.real / np.abs(upper), 1e-4, 0.5)
    # omega_i exp(zeta_i LOCAL): +-6 half-power widths, positive however damped the mode
    local = (freq[:, :n_bending, None] * np.exp(zeta[:, :n_bending, None] * LOCAL)
             ).reshape(batch, -1)
    # the slosh modes (a plant that names them): their own bands, kept out of the rigid's
    scols = (bending_poles(poles, N_SLOSH, r.kinds, "slosh") if r.kinds is not None
             else np.full((batch, N_SLOSH), -1))
    slosh = _taken(poles, scols)
    s_freq = np.abs(slosh.imag)
    s_zeta = np.clip(-slosh.real / np.abs(slosh), 1e-4, 0.5)
    s_width = np.maximum(6 * s_zeta, SLOSH_BAND)  # log half-width of a slosh mode's band
    s_local = (s_freq[:, :, None] * np.exp(s_width[:, :, None] * LOCAL / 6)).reshape(batch, -1)
    # a mode no state has (a plant without slosh modes, fewer bending modes than asked
    # for) brings no points; one some states lack brings them its grid's last point again
    local, s_local = (a[:, ~np.isnan(a).all(axis=0)] for a in (local, s_local))
    omega = np.sort(np.concatenate([np.broadcast_to(GRID, (batch, GRID.size)),
                                    np.nan_to_num(local, nan=GRID[-1]),
                                    np.nan_to_num(s_local, nan=GRID[-1])], axis=1), axis=1)

    L = r.on_axis(torch.as_tensor(omega)).numpy()
    on_pole = ~np.isfinite(L)  # an undamped mode's own frequency (a data book's zeta = 0)
    if on_pole.any():  # 0/0 there: the frequency moved off the pole by 1e-9
        omega = np.where(on_pole, omega * (1 + 1e-9), omega)
        L = r.on_axis(torch.as_tensor(omega)).numpy()
    magnitude = np.abs(L)
    gain = np.log(magnitude)
    # the rigid band: below half the first bending frequency (all of it without modes)
    split = np.where(np.isfinite(freq[:, 0]), 0.5 * freq[:, 0], np.inf)

    # crossings: gain (|L| = 1) and phase (L real, negative), located on ``part(L)``
    def crossings(value: np.ndarray, keep: np.ndarray, part) -> tuple[np.ndarray, ...]:
        change = (np.sign(value[:, 1:]) != np.sign(value[:, :-1])) & keep
        rows, cols = np.nonzero(change)
        at = r.rows(torch.as_tensor(rows))  # the crossings' states, taken once

        def L_at(w: np.ndarray) -> np.ndarray:
            return at.on_axis(torch.as_tensor(w, dtype=torch.float64)[:, None])[:, 0].numpy()

        w = _crossing(lambda w: part(L_at(w)), omega[rows, cols], omega[rows, cols + 1])
        return rows, w, L_at(w)

    gain_rows, gain_w, gain_L = crossings(gain, np.ones((batch, omega.shape[1] - 1), bool),
                                          lambda L: np.log(np.abs(L)))
    negative = (L.real[:, 1:] < 0) & (L.real[:, :-1] < 0)
    phase_rows, phase_w, phase_L = crossings(L.imag, negative, lambda L: L.imag)
    dc = _dc_crossing(r)
    s_lo, s_hi = s_freq * np.exp(-s_width), s_freq * np.exp(s_width)  # batch x N_SLOSH
    with np.errstate(invalid="ignore"):  # neighbouring slosh modes split at their means
        mid = np.sqrt(s_freq[:, 1:] * s_freq[:, :-1])
        s_lo[:, 1:] = np.where(np.isfinite(mid), np.maximum(s_lo[:, 1:], mid), s_lo[:, 1:])
        s_hi[:, :-1] = np.where(np.isfinite(mid), np.minimum(s_hi[:, :-1], mid), s_hi[:, :-1])

    def in_slosh(rows: np.ndarray, w: np.ndarray) -> np.ndarray:
        inside = (w[:, None] >= s_lo[rows]) & (w[:, None] <= s_hi[rows])
        return inside.any(axis=1)

    nan = np.full(batch, np.nan)
    phase_rigid = (phase_w < split[phase_rows]) & ~in_slosh(phase_rows, phase_w)
    gain_rigid = (gain_w < split[gain_rows]) & ~in_slosh(gain_rows, gain_w)
    # the gain margins: per state the critical factors nearest one from below and above
    # (:func:`gain_margins`, every state at once), the phase crossovers' and L(0)'s
    has_dc = np.isfinite(dc)
    low, high = gain_margins(np.concatenate([1.0 / np.abs(phase_L[phase_rigid]), dc[has_dc]]),
                             np.concatenate([phase_rows[phase_rigid], np.flatnonzero(has_dc)]),
                             batch)
    # the phase margin: per state the smallest at its rigid-body gain crossovers (a NaN
    # one, located on an undamped pole, first: it is the minimum, as NaN is to min)
    gain_phase = _phase_margin(gain_L)  # signed: the delay margin's lag below
    gain_pm = np.abs(gain_phase)
    pm, wc = nan.copy(), nan.copy()
    at = np.flatnonzero(gain_rigid)
    order = at[np.lexsort((at, np.nan_to_num(gain_pm[at], nan=-np.inf), gain_rows[at]))]
    first = order[np.r_[True, gain_rows[order][1:] != gain_rows[order][:-1]]] if at.size else at
    pm[gain_rows[first]], wc[gain_rows[first]] = gain_pm[first], gain_w[first]

    def band_margins(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, ...]:
        """Each state's peak |L| (dB) in ``[lo, hi]`` (`batch`), the mode's kind and
        margin: gain stabilised (-peak) below 0 dB, else the phase margin at its
        crossovers in the band (the smallest; NaN where it has none)."""
        band = (omega >= lo[:, None]) & (omega <= hi[:, None])
        has = band.any(axis=1)
        with np.errstate(divide="ignore"):
            peak = np.where(has, 20 * np.log10(np.where(band, magnitude, 0.0).max(axis=1)),
                            np.nan)
        inside = (gain_w >= lo[gain_rows]) & (gain_w <= hi[gain_rows])
        phase = np.full(batch, np.inf)
        np.minimum.at(phase, gain_rows[inside], gain_pm[inside])
        gain = has & (peak < 0)
        kind = np.where(gain, "gain", np.where(has, "phase", None)).astype(object)
        margin = np.where(gain, -peak, np.where(has & np.isfinite(phase), phase, np.nan))
        return peak, kind, margin

    peak = np.full((batch, n_bending), np.nan)
    kind = np.full((batch, n_bending), None, dtype=object)
    margin = np.full((batch, n_bending), np.nan)
    for j in range(n_bending):
        lo = split if j == 0 else np.sqrt(freq[:, j - 1] * freq[:, j])
        hi = np.where(np.isfinite(freq[:, j + 1]), np.sqrt(freq[:, j] * freq[:, j + 1]),
                      1.5 * freq[:, j])
        peak[:, j], kind[:, j], margin[:, j] = band_margins(lo, hi)
    n_slosh = int((scols >= 0).any(axis=0).sum())
    s_peak = np.full((batch, n_slosh), np.nan)
    s_kind = np.full((batch, n_slosh), None, dtype=object)
    s_margin = np.full((batch, n_slosh), np.nan)
    for j in range(n_slosh):
        s_peak[:, j], s_kind[:, j], s_margin[:, j] = band_margins(s_lo[:, j], s_hi[:, j])
    # the disk margin over the grid and every crossover
    worst = _disk_ratio(L).max(axis=1)
    for rows, values in ((gain_rows, gain_L), (phase_rows, phase_L)):
        np.maximum.at(worst, rows, _disk_ratio(values))
    alpha = 2.0 / worst
    disk_db = np.where(alpha < 2, 20 * np.log10((2 + alpha) / np.clip(2 - alpha, 1e-300, None)),
                       np.inf)
    unstable = (poles.real > 1e-6 * np.nan_to_num(freq[:, :1], nan=1.0)).sum(axis=1)
    # the delay margin: the smallest lag omega tau that brings a crossover to -180 deg
    lag = np.radians(gain_phase)
    lag = np.where(lag > 0, lag, lag + 2 * np.pi) / gain_w
    delay = np.full(batch, np.inf)
    known = np.isfinite(lag)  # a crossover located on an undamped pole has none
    np.minimum.at(delay, gain_rows[known], lag[known])
    return StateMargins(low, high, pm, wc, alpha, disk_db, np.degrees(2 * np.arctan(alpha / 2)),
                        peak, kind, margin, freq[:, :n_bending], unstable, delay,
                        (gain_rows, gain_w, gain_L), s_peak, s_kind, s_margin,
                        s_freq[:, :n_slosh])


def _disk_ratio(L: np.ndarray) -> np.ndarray:
    """``|(1 - L) / (1 + L)|``; 1 (its limit) where ``L`` is infinite: an undamped mode
    (a data book's zero damping) at its own frequency on the grid."""
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(np.isfinite(L), np.abs((1 - L) / (1 + L)), 1.0)


def bending_ratio(kind: np.ndarray, margin: np.ndarray, requirements: dict) -> np.ndarray:
    """Bending margins over their requirements: dB over ``bending_gain_db`` where the
    mode is gain stabilised, degrees over ``bending_phase_deg`` where phase stabilised
    (shapes as ``kind``; NaN where the margin is)."""
    need = np.where(kind == "gain", requirements["bending_gain_db"],
                    requirements["bending_phase_deg"])
    return margin / need


# -- along the trajectory ------------------------------------------------------------------
MARGINS = ("rigid_gain_margin_low_db", "rigid_gain_margin_high_db", "rigid_phase_margin_deg",
           "disk_gain_margin_db")
# the margins' worst direction: the lower gain margin is negative, worst nearest zero
WORST = {"rigid_gain_margin_low_db": "max", "rigid_gain_margin_high_db": "min",
         "rigid_phase_margin_deg": "min", "disk_gain_margin_db": "min"}


@dataclass(frozen=True)
class TrajectoryMargins:
    """Margins of `n_samples` vehicles at `n_mach` flight states each (arrays
    `n_samples x n_mach`, bending ones `n_samples x n_mach x N_BENDING`), the closed
    loop's rigid pitch pair (`n_samples x n_mach` complex, ``Im >= 0``), whether the
    closed loop is stable there, and the requirements (dB, degrees)."""

    mach: np.ndarray
    margins: StateMargins
    rigid_poles: np.ndarray
    closed_loop_stable: np.ndarray
    requirements: dict
    axis: str = "mach"  # what ``mach`` holds: Mach numbers, or a data book's time (s)

    def shaped(self, name: str) -> np.ndarray:
        value = getattr(self.margins, name)
        return value.reshape(*self.mach.shape, *value.shape[1:])

    def minimum(self, i: int = 0) -> dict:
        """Sample ``i``'s worst value of each margin along the trajectory and its Mach
        (``None`` where no state has that crossover)."""
        out = {}
        for name in MARGINS:
            v = self.shaped(name)[i]
            if not np.isfinite(v).any():
                out[name] = {"value": None, self.axis: None}
                continue
            j = int(np.nanargmax(v) if WORST[name] == "max" else
                    np.nanargmin(np.where(np.isfinite(v), v, np.inf)))
            out[name] = {"value": float(v[j]), self.axis: float(self.mach[i, j])}
        delay = self.shaped("delay_margin")[i]  # inf: no gain crossover at that state
        j = int(np.argmin(delay))
        out["delay_margin_s"] = ({"value": float(delay[j]), self.axis: float(self.mach[i, j])}
                                 if np.isfinite(delay[j]) else {"value": None, self.axis: None})
        margin = self.shaped("bending_margin")[i]
        kind = self.shaped("bending_kind")[i]
        r = self.requirements
        ratio = bending_ratio(kind, margin, r)
        ratio = np.where(np.isfinite(ratio), ratio, np.inf)  # no crossover: never the worst
        for k in range(margin.shape[1]):
            j = int(np.argmin(ratio[:, k]))
            out[f"bending_{k + 1}"] = {"value": plain(margin[j, k]), "kind": kind[j, k],
                                       self.axis: float(self.mach[i, j])}
        if self.n_slosh:
            margin, kind = self.shaped("slosh_margin")[i], self.shaped("slosh_kind")[i]
            need = {"bending_gain_db": r.get("slosh_gain_db", 6.0),
                    "bending_phase_deg": r.get("slosh_phase_deg", 30.0)}
            ratio = bending_ratio(kind, margin, need)
            ratio = np.where(np.isfinite(ratio), ratio, np.inf)
            for k in range(margin.shape[1]):
                j = int(np.argmin(ratio[:, k]))
                out[f"slosh_{k + 1}"] = {"value": plain(margin[j, k]), "kind": kind[j, k],
                                         self.axis: float(self.mach[i, j])}
        return out

    def worst(self) -> dict[str, np.ndarray]:
        """Each sample's worst value of every margin over its states (`n_samples` each:
        NaN where it has no crossover anywhere), the bending modes' and the slosh modes'
        as the ratio to their requirement (``bending_k_margin_ratio``,
        ``slosh_k_margin_ratio``; a mode with no crossover at a state counts 0 there)."""
        out = {}
        with np.errstate(invalid="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN: no crossover anywhere
            for name in MARGINS:
                pick = np.nanmax if WORST[name] == "max" else np.nanmin
                out[name] = pick(self.shaped(name), axis=1)
        r = self.requirements
        groups = [("bending", r)]
        if self.n_slosh:
            groups.append(("slosh", {"bending_gain_db": r["slosh_gain_db"],
                                     "bending_phase_deg": r["slosh_phase_deg"]}))
        for group, need in groups:
            ratio = bending_ratio(self.shaped(f"{group}_kind"), self.shaped(f"{group}_margin"),
                                  need)
            ratio = np.where(np.isfinite(ratio), ratio, 0.0)  # no crossover: fails
            for k in range(ratio.shape[2]):
                out[f"{group}_{k + 1}_margin_ratio"] = ratio[:, :, k].min(axis=1)
        return out

    @property
    def n_slosh(self) -> int:
        """The slosh modes reported (0 unless the plant names them)."""
        m = self.margins.slosh_margin
        return 0 if m is None else int(m.shape[1])

    def as_dict(self, i: int = 0) -> dict:
        """Sample ``i`` as the JSON of ``lvstab margins``."""
        m = self.margins
        at = lambda name: [plain(v) for v in self.shaped(name)[i]]  # noqa: E731
        bending = [{"mode": k + 1,
                    "frequency": [plain(v) for v in self.shaped("bending_frequency")[i][:, k]],
                    "peak_db": [plain(v) for v in self.shaped("bending_peak_db")[i][:, k]],
                    "kind": list(self.shaped("bending_kind")[i][:, k]),
                    "margin": [plain(v) for v in self.shaped("bending_margin")[i][:, k]]}
                   for k in range(m.bending_margin.shape[1])]
        slosh = {} if not self.n_slosh else {"slosh": [
            {"mode": k + 1,
             "frequency": [plain(v) for v in self.shaped("slosh_frequency")[i][:, k]],
             "peak_db": [plain(v) for v in self.shaped("slosh_peak_db")[i][:, k]],
             "kind": list(self.shaped("slosh_kind")[i][:, k]),
             "margin": [plain(v) for v in self.shaped("slosh_margin")[i][:, k]]}
            for k in range(self.n_slosh)]}
        return {self.axis: [float(x) for x in self.mach[i]],
                **{name: at(name) for name in MARGINS},
                "rigid_crossover": at("rigid_crossover"),
                "disk_phase_margin_deg": at("disk_phase_margin_deg"),
                "delay_margin_s": at("delay_margin"),
                "bending": bending, **slosh,
                "rigid_poles": [[float(p.real), float(p.imag)] for p in self.rigid_poles[i]],
                "closed_loop_stable": [bool(b) for b in self.closed_loop_stable[i]],
                "requirements": self.requirements,
                "minimum": self.minimum(i)}


def rigid_pair(values: np.ndarray, parts: LoopParts) -> np.ndarray:
    """Each state's closed-loop rigid pitch pair (``Im >= 0``): of the closed-loop poles
    below the bending modes, the one nearest the designed ``s_c`` (scheduled gains) or
    the complex one of smallest modulus (given gains)."""
    omega_c, zeta_c = parts.rigid["omega_c"].numpy(), parts.rigid["zeta_c"].numpy()
    out = np.empty(values.shape[0], dtype=complex)
    for i, row in enumerate(values):
        upper = row[(row.imag >= 0) & (np.abs(row) > 1e-9)]
        if np.isfinite(omega_c[i]):
            target = omega_c[i] * (-zeta_c[i] + 1j * np.sqrt(max(1 - zeta_c[i] ** 2, 0.0)))
            out[i] = upper[np.argmin(np.abs(upper - target))]
        else:
            complex_ = upper[upper.imag > 0]
            out[i] = complex_[np.argmin(np.abs(complex_))] if complex_.size else np.nan
    return out


def trajectory_margins(solver, params, mach: np.ndarray, *,
                       frequency_factors: np.ndarray | None = None,
                       trajectory=None) -> TrajectoryMargins:
    """The margins of every sample of ``params`` (resolved; a
    :class:`fem.flight.solver.Solver` with the loop) at the Mach numbers ``mach``
    (`n_samples x n_mach`, each row within the sample's trajectory); ``trajectory``:
    the samples' own (:func:`fem.flight.states.trajectories`), if at hand."""
    from fem.flight.states import trajectories

    traj = trajectories(solver.vehicle, params) if trajectory is None else trajectory
    n, k = mach.shape
    rows = np.repeat(np.arange(n), k)
    m, parts, _ = solver.loop_parts(params, traj, rows, mach.reshape(-1))
    return margins_at(m, parts, mach, solver.loop.requirements, solver.vehicle.omega1,
                      frequency_factors=frequency_factors)


def margins_at(m: Matrices, parts: LoopParts, at: np.ndarray, requirements: dict,
               scale: float, *, frequency_factors: np.ndarray | None = None,
               axis: str = "mach") -> TrajectoryMargins:
    """The margins of a plant's loop at states ``m``, ``parts`` (`n * k` of them, row
    major) laid out as ``at`` (`n x k`: Mach numbers, or a data book's ``axis``),
    whatever the plant; ``scale`` (rad/s) sets the closed loop's stability tolerance
    (``Re <= 1e-6 scale``)."""
    from fem.feedback import closed_loop

    n, k = at.shape
    sm = state_margins(m, parts, frequency_factors=frequency_factors)
    values = torch.linalg.eigvals(closed_loop(m, parts.feedback())).numpy()
    stable = (values.real <= 1e-6 * scale).all(axis=1)
    return TrajectoryMargins(at, sm, rigid_pair(values, parts).reshape(n, k),
                             stable.reshape(n, k), requirements, axis)
