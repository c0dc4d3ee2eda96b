"""Data-book vehicles (fem.flight.databook): units, sign conventions, the plant against
a characteristic polynomial written out by hand, the margins against python-control's
on a transfer function built here from the book's numbers, and bad input."""

import control as ct
import numpy as np
import pytest
import torch
import yaml

from fem.feedback import closed_loop
from fem.flight.databook.plant import DataBook, load_book
from fem.flight.databook.spec import databook_spec
from fem.flight.loop.margins import state_margins
from lvstab.errors import InputError

# one flight point, one mode, lvstab's conventions, SI
MU_ALPHA, MU_C, T_C = 2.0, 5.0, 2.0e6
W, ZETA, MASS, PHI_G, SLOPE = 20.0, 0.01, 8000.0, 0.9, -0.02  # rad/s, -, kg, -, rad/m
KP, KD, KI, TAU, KC = 1.5, 0.6, 0.3, 0.02, 25.0
WG, ZG = 60.0, 0.5  # a rate gyro's own dynamics, rad/s


def book_data(**control) -> dict:
    return {"kind": "databook", "units": "SI", "name": "hand",
            "flight_points": [{"time": 10.0, "mu_alpha": MU_ALPHA, "mu_c": MU_C,
                               "thrust": T_C,
                               "modes": [{"frequency": W, "damping": ZETA,
                                          "generalised_mass": MASS,
                                          "gimbal_displacement": PHI_G,
                                          "slopes": {"gyro": SLOPE}}]}],
            "control": {"attitude_sensor": "gyro", "rate_gyro": "gyro",
                        "gains": {"K_p": KP, "K_d": KD}, **control}}


def closed_poles(book: DataBook) -> np.ndarray:
    m, parts = book.loop_parts(book.points[:1])
    v = torch.linalg.eigvals(closed_loop(m, parts.feedback()))[0].numpy()
    return np.sort_complex(v[np.abs(v) > 1e-9])  # the drift's two poles at the origin


def hand_polynomial(integral: bool, gyro: bool = False) -> np.poly1d:
    """1 + L = 0 written out: the sensor reads theta - phi'(x_s) q, so per unit delta
    ``-[mu_c / (s^2 - mu_alpha) + c / (s^2 + 2 zeta w s + w^2)]`` with ``c = T_c phi_g
    phi' / M``; the law ``K_p + K_d s`` (with a gyro ``K_p + K_d s w_g^2 / (s^2 + 2
    zeta_g w_g s + w_g^2)``; times ``(s + K_I) / s`` and the lag ``1 / (tau s + 1)``), the
    actuator ``K_c / (s + K_c)``."""
    s2 = np.poly1d([1.0, 0.0, -MU_ALPHA])
    mode = np.poly1d([1.0, 2 * ZETA * W, W * W])
    c = T_C * PHI_G * SLOPE / MASS
    plant_num = MU_C * mode + c * s2  # over s2 * mode, and a minus sign
    g_den = np.poly1d([1.0, 2 * ZG * WG, WG * WG]) if gyro else np.poly1d([1.0])
    pd = KP * g_den + np.poly1d([KD * (WG * WG if gyro else 1.0), 0.0])
    law = pd * (np.poly1d([1.0, KI]) if integral else 1)
    law_den = (np.poly1d([1.0, 0.0]) if integral else 1) * np.poly1d([TAU, 1.0]) * g_den
    act = np.poly1d([KC])
    act_den = np.poly1d([1.0, KC])
    return s2 * mode * law_den * act_den + law * act * plant_num


@pytest.mark.parametrize("integral, gyro", [(False, False), (True, False), (True, True)])
def test_one_mode_closed_loop_against_the_hand_polynomial(integral, gyro):
    """The closed loop's poles (lvstab's state blocks: first-order actuator, lag,
    integrator, the rate gyro's own dynamics) equal the roots of the polynomial
    multiplied out by hand (1e-8 of their modulus: two eigen-solutions of
    well-separated roots)."""
    control = {"actuator": {"order": 1, "omega": KC}, "filters": [{"type": "lag", "tau": TAU}]}
    if integral:
        control["integral"] = KI
    if gyro:
        control["rate_gyro_dynamics"] = {"omega": WG, "zeta": ZG}
    book = DataBook(databook_spec(book_data(**control)))
    ours = closed_poles(book)
    hand = np.sort_complex(hand_polynomial(integral, gyro).roots)
    assert ours.size == hand.size
    for r in hand:
        assert np.abs(ours - r).min() <= 1e-8 * max(1.0, abs(r))


@pytest.mark.parametrize("gyro", [False, True])
def test_margins_against_python_control(gyro):
    """The margins engine on the data book against python-control's stability_margins
    on the loop as a transfer function built here from the book's numbers (tf products:
    nothing of lvstab's), the rigid band's gain and phase margins; with the rate gyro's
    own dynamics too."""
    control = {"actuator": {"order": 1, "omega": KC}, "filters": [{"type": "lag", "tau": TAU}],
               "integral": KI}
    if gyro:
        control["rate_gyro_dynamics"] = {"omega": WG, "zeta": ZG}
    book = DataBook(databook_spec(book_data(**control)))
    m, parts = book.loop_parts(book.points[:1])
    sm = state_margins(m, parts)
    s = ct.tf("s")
    c = T_C * PHI_G * SLOPE / MASS
    plant = MU_C / (s**2 - MU_ALPHA) + c / (s**2 + 2 * ZETA * W * s + W**2)
    rate = WG**2 / (s**2 + 2 * ZG * WG * s + WG**2) if gyro else 1
    L = (KP + KD * s * rate) * (s + KI) / s / (TAU * s + 1) * KC / (s + KC) * plant
    # python-control's frequency-data margins on a grid of relative spacing 1e-3,
    # smoothly interpolated (its polynomial route loses digits at this order)
    omega = np.geomspace(0.05, 600.0, 10_001)
    gm, pm, _, wpc, wgc, _ = ct.stability_margins(ct.frd(L, omega, smooth=True),
                                                  returnall=True)
    split = 0.5 * W
    gm, wpc, pm, wgc = (np.asarray(x) for x in (gm, wpc, pm, wgc))
    low = gm[(wpc < split) & (gm < 1)].max()
    # both locate a crossing of an analytic function (ours bisected to 1e-12, its spline
    # through 1e-3 spacing): 1e-6 dB and degree
    assert 20 * np.log10(low) == pytest.approx(sm.rigid_gain_margin_low_db[0], abs=1e-6)
    rigid_pm = np.abs(pm[wgc < split]).min()
    assert rigid_pm == pytest.approx(sm.rigid_phase_margin_deg[0], abs=1e-6)


def test_each_bending_margin_is_its_own_bands():
    """CR-826's Appendix A book: three undamped modes, all phase stabilised, with gain
    crossovers above the first mode's band. Each mode's margin is the smallest phase
    margin over the crossovers in its own band only (between the geometric means with
    its neighbours, the first from half its frequency, the last to 1.5 times it),
    checked here crossover by crossover against that rule (fem.flight.loop.margins)."""
    from fem.flight.databook.cr826 import example
    from fem.flight.loop.crossings import phase_margin

    book = example("appendix")
    m, parts = book.loop_parts(book.points)
    sm = state_margins(m, parts)
    rows, w, L = sm.crossovers
    f = sm.bending_frequency
    n = book.n_modes
    checked = 0
    for i in range(len(book.points)):
        for j in range(n):
            lo = 0.5 * f[i, 0] if j == 0 else np.sqrt(f[i, j - 1] * f[i, j])
            hi = np.sqrt(f[i, j] * f[i, j + 1]) if j + 1 < n else 1.5 * f[i, j]
            mine = [abs(float(phase_margin(L[k]))) for k in range(rows.size)
                    if rows[k] == i and lo <= w[k] <= hi]
            assert sm.bending_kind[i, j] == "phase" and mine
            assert sm.bending_margin[i, j] == pytest.approx(min(mine), rel=1e-12)
            checked += int(any(rows[k] == i and w[k] > hi for k in range(rows.size)))
    assert checked  # crossovers above some band: the band's limit is what is tested


def test_units_us_and_si_give_one_loop():
    """The same book in US customary units (slug, ft, lbf; slopes in rad/ft) and in SI
    gives the same closed loop (1e-9 relative: the conversion's round-off)."""
    si = book_data(actuator={"order": 1, "omega": KC})
    us = yaml.safe_load(yaml.safe_dump(si))
    us["units"] = "US"
    pt = us["flight_points"][0]
    pt["thrust"] = T_C / 4.4482216152605
    mode = pt["modes"][0]
    mode["generalised_mass"] = MASS / 14.593902937206364
    mode["slopes"] = {"gyro": SLOPE * 0.3048}
    a, b = (closed_poles(DataBook(databook_spec(d))) for d in (si, us))
    assert np.abs(a - b).max() <= 1e-9 * np.abs(a).max()
    # a value with its unit, in the file's system, is the same number
    us["flight_points"][0]["modes"][0]["generalised_mass"] = f"{MASS / 14.593902937206364!r} slug"
    assert np.abs(closed_poles(DataBook(databook_spec(us))) - a).max() <= 1e-9 * np.abs(a).max()


def test_conventions_reproduce_the_same_loop():
    """A source with CR-826's conventions (delta nose up, the mode force -T_c phi delta,
    slopes as the gyro's rotation) and lvstab's own, describing one vehicle: one loop.
    The CR-826 file's numbers are lvstab's with the mode's displacement kept and its
    slope negated (the product phi_g phi' = -Y sigma, module docstring)."""
    ours = book_data(actuator={"order": 1, "omega": KC})
    theirs = yaml.safe_load(yaml.safe_dump(ours))
    theirs["conventions"] = {"delta": "nose_up", "mode_force": "minus", "slope": "rotation"}
    theirs["flight_points"][0]["modes"][0]["slopes"] = {"gyro": -SLOPE}
    a, b = (closed_poles(DataBook(databook_spec(d))) for d in (ours, theirs))
    assert np.abs(a - b).max() <= 1e-12 * np.abs(a).max()
    # delta taken as lvstab's: the mode's force now opposes the rigid moment's sense
    theirs["conventions"] = {"mode_force": "minus", "slope": "rotation"}
    c = closed_poles(DataBook(databook_spec(theirs)))
    assert np.abs(a - c).max() > 1e-3


def test_between_flight_points_is_linear():
    data = book_data()
    second = yaml.safe_load(yaml.safe_dump(data["flight_points"][0]))
    second["time"], second["mu_c"] = 20.0, 7.0
    second["modes"][0]["frequency"] = 30.0
    data["flight_points"].append(second)
    book = DataBook(databook_spec(data))
    n = book.numbers(np.array([12.5]))
    assert n["mu_c"][0] == pytest.approx(MU_C + 0.25 * 2.0)
    assert n["frequency"][0, 0] == pytest.approx(W + 0.25 * 10.0)
    with pytest.raises(InputError, match=r"runs 10\.\.20"):
        book.numbers(np.array([25.0]))


@pytest.mark.parametrize("edit, message", [
    (lambda d: d["flight_points"][0]["modes"][0].pop("generalised_mass"),
     "flight_points.0.modes.0.generalised_mass"),
    (lambda d: d["flight_points"][0]["modes"][0].update(frequency=-20.0),
     "flight_points.0.modes.0.frequency"),
    (lambda d: d["control"].update(rate_gyro="SN400"), "control.rate_gyro: station 'SN400'"),
    (lambda d: d["flight_points"][0]["modes"][0].update(generalised_mass="8000 slug"),
     "is in US units but the file's units are SI"),
    (lambda d: d.pop("units"), "units"),
    (lambda d: d["flight_points"][0].pop("thrust"), "thrust"),
    (lambda d: d["control"].update(actuator={"order": 1, "omega": 30, "zeta": 0.7}) or
     d["flight_points"][0].update(mu_c=-1), "flight_points.0.mu_c"),
])
def test_bad_input_names_the_field(edit, message):
    data = book_data()
    edit(data)
    with pytest.raises(InputError, match=message.replace(".", r"\.").replace("(", r"\(")):
        databook_spec(data)


def test_set_paths(tmp_path):
    """``--set`` on a data book: a number by its path (in the file's units), a control
    number; an unknown path refused."""
    path = tmp_path / "book.yaml"
    path.write_text(yaml.safe_dump(book_data(actuator={"order": 1, "omega": KC})))
    base = closed_poles(load_book(path))
    moved = closed_poles(load_book(path, {"flight_points/0/modes/0/frequency": 25.0}))
    assert np.abs(moved).max() != pytest.approx(np.abs(base).max())
    scaled = load_book(path, {"control/gain_scale": 2.0})
    assert float(scaled.law(1).gain_scale[0]) == 2.0
    with pytest.raises(InputError, match="no such number"):
        load_book(path, {"flight_points/0/modes/3/frequency": 1.0})
    with pytest.raises(InputError, match="no such control number"):
        load_book(path, {"control/nonsense": 1.0})


def test_integral_switched_off_for_some_states_of_a_batch():
    """A batch whose states differ in K_I (a campaign varying control/integral): a
    state with K_I = 0 gets the identity section, and its closed loop is that of the
    book without the integral term (the identity's own pole at -1000 aside)."""
    control = {"actuator": {"order": 1, "omega": KC}, "filters": [{"type": "lag", "tau": TAU}],
               "integral": KI}
    book = DataBook(databook_spec(book_data(**control)))
    m, parts = book.loop_parts(np.repeat(book.points[:1], 2),
                               {"control/integral": np.array([KI, 0.0])})
    values = torch.linalg.eigvals(closed_loop(m, parts.feedback())).numpy()
    without = np.sort_complex(hand_polynomial(False).roots)
    with_ = np.sort_complex(hand_polynomial(True).roots)
    off = values[1][np.abs(values[1]) > 1e-9]
    on = values[0][np.abs(values[0]) > 1e-9]
    for r in with_:
        assert np.abs(on - r).min() <= 1e-8 * max(1.0, abs(r))
    for r in [*without, -1e3]:
        assert np.abs(off - r).min() <= 1e-8 * max(1.0, abs(r))


def test_zero_frequency_gain_margin_of_a_short_period_plant():
    """No integrator, no mode: L(0) = -K_p mu_c / mu_alpha is finite, real and negative,
    and the lower gain margin is 20 log10(mu_alpha / (K_p mu_c)), where a real pole
    passes the origin (closed form; no phase crossover on the frequency grid)."""
    data = book_data(actuator={"order": 1, "omega": KC})
    data["flight_points"][0]["modes"] = []
    data["flight_points"][0].pop("thrust")
    book = DataBook(databook_spec(data))
    m, parts = book.loop_parts(book.points[:1])
    sm = state_margins(m, parts)
    assert sm.rigid_gain_margin_low_db[0] == pytest.approx(
        20 * np.log10(MU_ALPHA / (KP * MU_C)), abs=1e-6)


def test_an_undamped_mode_on_the_frequency_grid():
    """CR-826's modes are undamped: the margins' grid holds each mode's own frequency,
    where the loop is 0/0; the margin must still come from its crossovers, whatever
    the frequency (a campaign varies it)."""
    from fem.flight.databook.cr826 import example

    for frequency in (34.15, 36.92, 39.74, 41.93, 43.62):
        book = example("case-d", {"flight_points/0/modes/0/frequency": frequency})
        m, parts = book.loop_parts(book.points)
        sm = state_margins(m, parts)
        assert sm.bending_kind[0, 0] == "phase" and 60 < sm.bending_margin[0, 0] < 100, frequency
        assert np.isfinite(sm.bending_peak_db[0, 0]), frequency  # read off the pole
