"""When a response diverges (fem.flight.transient.divergence), on signals whose growth
is known in closed form."""

import numpy as np
import pytest

from fem.flight.transient.divergence import GROWTH, divergence, envelope, grown_by


def swing(t, sigma, t0=0.0, w=70.0):
    """A mode decaying at 1/s until ``t0``, then growing at ``sigma``: ``a(t) sin(w t)``."""
    a = np.where(t < t0, np.exp(-(t - t0)), np.exp(sigma * (t - t0)))
    return a * np.sin(w * t)


def test_the_envelope_holds_the_last_periods_peak():
    t = np.linspace(0, 2, 4001)
    y = np.sin(70.0 * t)[None]
    env = envelope(t, y, 2 * np.pi / 70.0)
    assert np.all(env[0, t > 0.1] == pytest.approx(1.0, abs=2e-4))  # (w dt / 2)^2 / 2


def test_a_growing_mode_diverges_from_its_lowest_point_and_a_decaying_one_does_not():
    """Decaying at 1/s to t0 = 2 s, then growing at 3/s: the envelope passes ten times
    its first second's (its scale: e^2 at t = 0, relative to t0), and the divergence
    starts at t0 (to one period); the largest growth, at the end, is e^(9 - 2); a decay
    after t0 (sigma = -0.5) never diverges."""
    t = np.linspace(0, 5, 20001)
    period = 2 * np.pi / 70.0
    d = divergence(t, np.stack([swing(t, 3.0, 2.0), swing(t, -0.5, 2.0)]), period)
    assert d["diverged"].tolist() == [True, False]
    assert d["start"][0] == pytest.approx(2.0, abs=period)
    assert np.isnan(d["start"][1]) and d["growth"][1] < 1
    # the last peak lies up to a period before the end: e^(-3 period) = 0.76 of the end's
    assert np.exp(7.0 - 3.0 * period) * 0.999 <= d["growth"][0] <= np.exp(7.0) * 1.001
    assert GROWTH == 10.0


def test_grown_by_e_is_one_over_the_growth_rate_after_the_reference():
    t = np.linspace(0, 4, 40001)
    y = swing(t, 2.0, 1.0)[None]
    period = 2 * np.pi / 70.0  # the envelope holds the last peak: a period at most
    assert grown_by(t, y, period, 1.5)[0] == pytest.approx(1.5 + 0.5, abs=period)
    assert np.isnan(grown_by(t, swing(t, -1.0, 1.0)[None], 0.09, 1.5)[0])
