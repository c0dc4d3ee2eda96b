"""The margins' peaks and their reading (fem.flight.loop.margins): each mode's peak against
python-control's frequency response of the loop built from the numbers alone
(tests/fem/test_control.py's ``_python_control_loop``), a peak between -6 and 0 dB as
the module docstring classifies it, and the poles' names on the full route with a tank
against the reduced route's (its coordinates named by kind, another branch of the
naming)."""

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from fem.flight.ascent.parameters import Parameters
from fem.flight.ascent.states import trajectories
from fem.flight.definition.vehicle import load_vehicle
from fem.flight.loop.locus import root_locus
from fem.flight.loop.margins import state_margins
from fem.flight.loop.residues import residues
from fem.flight.search.solver import Solver
from tests.fem.test_control import _python_control_loop

pytestmark = pytest.mark.xdist_group("control")


def _states(name: str, mach, method: str = "reduced"):
    v = load_vehicle(name)
    p = Parameters().resolved(v.chamber_pressure)
    mach = np.asarray(mach, dtype=float)
    solver = Solver(v, method, loop=True)
    m, parts, _ = solver.loop_parts(p, trajectories(v, p), np.zeros(mach.size, int), mach)
    return v, solver, m, parts


def _one(m, parts, i: int):
    import torch

    from fem.matrices import Matrices

    rows = torch.tensor([i])
    return Matrices(*(X[rows] for X in (m.M, m.C, m.K))), parts.rows(rows)


def _band_peak_db(loop, lo: float, hi: float) -> float:
    """The largest ``|L(i omega)|`` in ``[lo, hi]`` (dB) of a python-control system: a grid
    of 2001 points, then the bounded scalar search between the best one's neighbours
    (to 1e-12 in ``log omega``)."""
    w = np.geomspace(lo, hi, 2001)
    mag = np.abs(loop(1j * w)).ravel()
    j = int(np.argmax(mag))
    a, b = np.log(w[max(j - 1, 0)]), np.log(w[min(j + 1, w.size - 1)])
    best = minimize_scalar(lambda x: -abs(complex(loop(1j * np.exp(x)))), bounds=(a, b),
                           method="bounded", options={"xatol": 1e-12})
    return float(20 * np.log10(max(-best.fun, mag[j])))


def test_a_peak_between_minus_6_and_0_db_is_gain_stabilised_and_short():
    """``default-liquid``'s slosh mode from about Mach 2.2: its band's peak (python-
    control's, on the band the margins use: ``f exp(+-0.2)``, six half-power widths
    being less) lies between -6 and 0 dB; the margins call it gain stabilised with the
    margin ``-peak`` (no crossover: a phase margin would be none), which is short of
    the 6 dB requirement at every such state (the campaign's ratio below one). The
    peak lies on the band's low edge, a grid point: to 1e-6 dB."""
    mach = [2.2, 2.4, 2.6]
    _, solver, m, parts = _states("default-liquid", mach)
    sm = state_margins(m, parts)
    need = solver.loop.requirements["slosh_gain_db"]
    for i in range(len(mach)):
        f = sm.slosh_frequency[i, 0]
        peak = _band_peak_db(_python_control_loop(*_one(m, parts, i)), f * np.exp(-0.2),
                             f * np.exp(0.2))
        assert -6 < peak < 0
        assert sm.slosh_peak_db[i, 0] == pytest.approx(peak, abs=1e-6)
        assert sm.slosh_kind[i, 0] == "gain"
        assert sm.slosh_margin[i, 0] == pytest.approx(-peak, abs=1e-6)
        assert sm.slosh_margin[i, 0] < need


def test_each_bending_peak_is_python_controls_to_the_local_grids_spacing():
    """The bending modes' peaks at five states of ``default-controlled`` (modes 1-3,
    damping 0.010-0.027) against python-control's largest ``|L|`` within six
    half-power widths of each mode (found to 1e-12 in ``log omega``): the margins read
    ``|L|`` on ``omega_i exp(zeta_i LOCAL)``, a point every ``0.25 zeta_i`` in ``log
    omega``, so the true peak is at most ``0.125 zeta_i`` from one of them, where a
    resonance is ``1 / sqrt(1 + 0.125^2)`` of its top: 0.067 dB below it at most,
    never above. The base grid alone (a point every 0.0134) would be up to 1.5 dB
    low for the first mode."""
    bound = 10 * np.log10(1 + 0.125**2)  # the design's spacing, not read from the code
    mach = [0.3, 0.9, 1.4, 2.0, 2.6]
    _, _, m, parts = _states("default-controlled", mach)
    sm = state_margins(m, parts)
    poles = residues(m, parts).poles.numpy()
    for i in range(len(mach)):
        loop = _python_control_loop(*_one(m, parts, i))
        for j in range(3):
            f = sm.bending_frequency[i, j]
            lam = poles[i, np.argmin(np.abs(poles[i] - 1j * f))]
            zeta = -lam.real / abs(lam)
            peak = _band_peak_db(loop, f * np.exp(-6 * zeta), f * np.exp(6 * zeta))
            assert peak - bound <= sm.bending_peak_db[i, j] <= peak + 1e-9, (mach[i], j)


def test_the_full_route_with_a_tank_names_its_poles_as_the_reduced_route():
    """``default-liquid`` on the full model (the mesh's dofs: ``structure``, its poles
    named by modulus, the four lowest rigid) and on the reduced route (the basis' rigid
    and bending modes named by their coordinates): every open-loop pole below 500 rad/s
    has the same name on both (the routes' poles within 1e-3 of each other), so the
    margins read the same modes (the bending and slosh margins to 1e-3, the
    truncation's), and the root locus names its branches alike."""
    mach = [0.5, 1.5, 2.5]
    _, _, m_f, parts_f = _states("default-liquid", mach, "full")
    v, _, m_r, parts_r = _states("default-liquid", mach, "reduced")
    full, reduced = residues(m_f, parts_f), residues(m_r, parts_r)
    for i in range(len(mach)):
        pf, pr = full.poles.numpy()[i], reduced.poles.numpy()[i]
        low = np.flatnonzero(np.abs(pf) < 500)
        assert low.size >= 12  # rigid 4, slosh 2, bending 1-3 in pairs
        for j in low:
            k = int(np.argmin(np.abs(pr - pf[j])))
            assert abs(pr[k] - pf[j]) <= 1e-3 * max(1.0, abs(pf[j]))
            assert full.kinds[i, j] == reduced.kinds[i, k], (mach[i], pf[j])
        assert sorted(full.kinds[i, low]).count("rigid") == 4
    sm_f, sm_r = state_margins(m_f, parts_f), state_margins(m_r, parts_r)
    np.testing.assert_allclose(sm_f.bending_margin, sm_r.bending_margin, rtol=1e-3, atol=1e-3)
    np.testing.assert_allclose(sm_f.slosh_margin, sm_r.slosh_margin, rtol=1e-3, atol=1e-3)
    np.testing.assert_allclose(sm_f.rigid_phase_margin_deg, sm_r.rigid_phase_margin_deg,
                               rtol=1e-3)
    gains = np.geomspace(0.2, 5.0, 40)
    labels = []
    for m, parts in ((m_f, parts_f), (m_r, parts_r)):
        one = _one(m, parts, 1)
        locus = root_locus(*one, gains, gain_scale=1.0, scale=v.omega1)
        start = locus.poles[0]
        keep = np.abs(start) < 200
        labels.append(sorted(np.asarray(locus.labels)[keep]))
    assert labels[0] == labels[1]
    assert {"rigid", "slosh 1", "bending 1"} <= set(labels[0])
