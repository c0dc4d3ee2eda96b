"""Where the loop crosses: gain crossovers (``|L| = 1``) and phase crossovers (``L``
real and negative) located on ``L`` itself (:func:`locate_crossing`), the gain margins
from the critical factors (:func:`gain_margins`), the phase margin of a point
(:func:`phase_margin`) and the zero-frequency crossing (:func:`dc_crossing`).
"""


import numpy as np
import torch

from fem.flight.loop.residues import Residues

BISECTIONS = 40  # steps of a crossing's search at most


CROSSING_TOL = 1e-14  # a crossing's bracket in log omega when found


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


def wrap_degrees(phase_deg: np.ndarray) -> np.ndarray:
    return (phase_deg + 180.0) % 360.0 - 180.0


def phase_margin(L: np.ndarray) -> np.ndarray:
    """``180 + arg L`` in degrees, wrapped to (-180, 180]: signed, the lag margin if
    positive."""
    return wrap_degrees(180.0 + np.degrees(np.angle(L)))


def locate_crossing(f, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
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


def dc_crossing(r: Residues) -> np.ndarray:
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
