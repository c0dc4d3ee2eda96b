"""Stability margins of the attitude loop at flight states (spec section 12).

The loop is broken at the actuator command ``delta_c``: ``L(s) = -F(s) A(s) K_y
P(s)``, filters and delay ``F``, actuator ``A``, the structure with its sensors
``P(s) = (S_q + s S_v) (s^2 M + s C + K)^-1 (b + s^2 h)`` and the gains ``K_y``,
signed so that the closed loop's characteristic equation is ``1 + L(s) = 0``. The
structure's part comes from its modal form (:mod:`fem.flight.loop.residues`).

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

Crossovers are bracketed on the grid and located on ``L`` itself
(:mod:`fem.flight.loop.crossings`); along trajectories:
:mod:`fem.flight.loop.trajectory_margins`.
"""

from dataclasses import dataclass

import numpy as np
import torch

from fem.flight.loop.crossings import dc_crossing, gain_margins, locate_crossing, phase_margin
from fem.flight.loop.parts import LoopParts
from fem.flight.loop.residues import (
    GRID,
    N_BENDING,
    N_SLOSH,
    Residues,
    bending_poles,
    residues,
    taken,
)
from fem.matrices import Matrices

SLOSH_BAND = 0.2  # a slosh mode's band: at least its frequency x exp(+-0.2), +-20 %
LOCAL = np.linspace(-6.0, 6.0, 49)  # each bending mode: omega_i exp(zeta_i LOCAL)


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


def state_margins(m: Matrices, parts: LoopParts, n_bending: int = N_BENDING,
                  frequency_factors: np.ndarray | None = None,
                  modal: Residues | None = None) -> StateMargins:
    """The margins of the loop at every state of the batch (module docstring);
    ``frequency_factors`` (`batch x n_bending`) multiply the bending modes' open-loop
    poles (their residues kept: the frequency-uncertainty rule). ``modal``: the
    plant's modal form at these states (:func:`residues` of the same ``m`` and plant
    readings, any law), if at hand: only the law of ``parts`` is then new."""
    r = residues(m, parts) if modal is None else modal.with_parts(parts)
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
    omega, freq, scols, s_freq, s_width = _grid(poles, cols, r.kinds, n_bending)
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

        w = locate_crossing(lambda w: part(L_at(w)), omega[rows, cols], omega[rows, cols + 1])
        return rows, w, L_at(w)

    gain_rows, gain_w, gain_L = crossings(gain, np.ones((batch, omega.shape[1] - 1), bool),
                                          lambda L: np.log(np.abs(L)))
    negative = (L.real[:, 1:] < 0) & (L.real[:, :-1] < 0)
    phase_rows, phase_w, phase_L = crossings(L.imag, negative, lambda L: L.imag)
    dc = dc_crossing(r)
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
    gain_phase = phase_margin(gain_L)  # signed: the delay margin's lag below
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


def _grid(poles: np.ndarray, cols: np.ndarray, kinds: np.ndarray | None, n_bending: int
          ) -> tuple[np.ndarray, ...]:
    """The margins' frequency grid of each state (`batch x m`, sorted): the base
    :data:`GRID`, each bending mode's local points and each slosh mode's band; with the
    bending modes' frequencies (``cols``: their poles, :func:`bending_poles`), the slosh
    modes' columns, frequencies and bands' log half-widths."""
    batch = poles.shape[0]
    upper = taken(poles, cols)
    freq = np.abs(upper.imag)
    zeta = np.clip(-upper.real / np.abs(upper), 1e-4, 0.5)
    # omega_i exp(zeta_i LOCAL): +-6 half-power widths, positive however damped the mode
    local = (freq[:, :n_bending, None] * np.exp(zeta[:, :n_bending, None] * LOCAL)
             ).reshape(batch, -1)
    # the slosh modes (a plant that names them): their own bands, kept out of the rigid's
    scols = (bending_poles(poles, N_SLOSH, kinds, "slosh") if kinds is not None
             else np.full((batch, N_SLOSH), -1))
    slosh = taken(poles, scols)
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
    return omega, freq, scols, s_freq, s_width


def frequency_grid(r: Residues, n_bending: int = N_BENDING) -> np.ndarray:
    """The frequency grid :func:`state_margins` reads the loop of ``r`` on (`batch x m`,
    rad/s): the plant's alone (its poles), whatever the law."""
    poles = r.poles.numpy()
    return _grid(poles, bending_poles(poles, n_bending + 1, r.kinds), r.kinds, n_bending)[0]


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


