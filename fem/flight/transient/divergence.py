"""When a response diverges, and where along the trajectory it starts.

A response's envelope is its magnitude's trailing maximum over one period of the
first bending mode at rest (:func:`envelope`: long enough to hold a bending mode's
peaks, short beside the rigid loop's period and the burn). A response to an initial
error **diverges** when its envelope grows past :data:`GROWTH` times its largest value
over the first ``settle`` seconds (the response's own scale: its first swing); the
divergence **starts** at the envelope's lowest value between then and the crossing,
the time (and Mach number) after which it only grew. A decaying or neutrally
oscillating response never diverges; a slightly unstable one that does not grow
tenfold within the window does not either (the window is the measure's).

Shapes: `B` responses, `T` times.
"""

import numpy as np
from scipy.ndimage import maximum_filter1d

GROWTH = 10.0  # an envelope this many times its first swing's: diverged


def envelope(t: np.ndarray, y: np.ndarray, period: float) -> np.ndarray:
    """The trailing maximum of ``|y|`` (`B x T`) over ``period`` seconds."""
    width = max(1, int(np.ceil(period / float(t[1] - t[0]))))
    # maximum_filter1d is centred: shift by half the width to trail
    centred = maximum_filter1d(np.abs(y), size=width, axis=1, mode="nearest")
    shift = width // 2
    out = np.empty_like(centred)
    out[:, shift:] = centred[:, : centred.shape[1] - shift]
    out[:, :shift] = centred[:, :1]
    return out


def divergence(t: np.ndarray, y: np.ndarray, period: float, settle: float = 1.0,
               growth: float = GROWTH, mach: np.ndarray | None = None) -> dict:
    """Whether each response ``y`` (`B x T`) diverges after its first ``settle``
    seconds: ``diverged`` (`B` bool), ``start`` (`B`: the time of the envelope's
    lowest value before it crossed; NaN where it did not), ``growth`` (`B`: the
    envelope's largest value after ``settle`` over its scale) and, given each
    response's Mach number ``mach`` (`B x T`), the Mach number at ``start`` (NaN where
    it did not diverge)."""
    env = envelope(t, y, period)
    first = t <= t[0] + settle
    if first.all() or not first.any():
        raise ValueError(f"the window is not longer than its first {settle:g} s")
    scale = env[:, first].max(axis=1)
    later, tt = env[:, ~first], t[~first]
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(scale[:, None] > 0, later / scale[:, None], np.inf)
    over = ratio >= growth
    diverged = over.any(axis=1)
    cross = np.argmax(over, axis=1)
    start = np.full(y.shape[0], np.nan)
    at = np.full(y.shape[0], np.nan)
    offset = int(first.sum())
    for b in np.flatnonzero(diverged):
        j = int(np.argmin(later[b, : cross[b] + 1]))
        start[b] = tt[j]
        if mach is not None:
            at[b] = mach[b, offset + j]
    out = {"diverged": diverged, "start": start, "growth": ratio.max(axis=1)}
    if mach is not None:
        out["mach"] = at
    return out


def grown_by(t: np.ndarray, y: np.ndarray, period: float, at: float,
             factor: float = np.e) -> np.ndarray:
    """The first time after ``at`` at which the envelope of ``y`` (`B x T`) is
    ``factor`` times its value at ``at`` (`B`; NaN where it never is)."""
    env = envelope(t, y, period)
    i = int(np.searchsorted(t, at))
    ref = env[:, min(i, t.size - 1)]
    out = np.full(y.shape[0], np.nan)
    for b in range(y.shape[0]):
        above = np.flatnonzero(env[b, i:] >= factor * ref[b])
        if not above.size:
            continue
        j = i + int(above[0])
        if j == i:  # a zero reference: grown at once
            out[b] = t[i]
            continue
        lo, hi = env[b, j - 1], env[b, j]  # lo < factor ref <= hi: linear between
        out[b] = t[j - 1] + (factor * ref[b] - lo) / (hi - lo) * (t[j] - t[j - 1])
    return out
