"""NASA CR-826 (Greensite 1967) reproduced: what the book prints
(docs/examples/cr826-readings.yaml, read on the rendered pages) against lvstab's
computation from the example vehicle files alone (fem.flight.databook.cr826).

Tolerances: a printed number to its printed digits (half a unit in the last one); a
root-locus point read off a figure to 1.0/s (the figures' tick marks give a reading to
0.15/s; the loci of 1967 are sketched through computed points, and lvstab's branches
lie within 1.0/s of every labelled point but the ones named below); a crossing gain to
10 %; the footnote's "on the order of 6 db" to 1 dB, "about 85 degrees" to 5 degrees.
Where lvstab and a figure disagree the test says so and docs/validation.md explains.
"""

import numpy as np
import pytest
import yaml

from fem.flight.databook import cr826
from fem.flight.databook.spec import FlightPointSpec

READINGS = yaml.safe_load((cr826.EXAMPLES / "cr826-readings.yaml").read_text())
FIG31_SLOPE = {"flight_points/0/modes/0/slopes/SN400": 0.040}  # docs/validation.md


def printed(value: float, reference: float) -> bool:
    """``value`` rounds to ``reference`` as printed (half a unit in its last digit)."""
    text = f"{reference!r}"
    digits = len(text.split(".")[1]) if "." in text else 0
    return abs(value - reference) <= 0.5 * 10.0**-digits + 1e-12


@pytest.fixture(scope="module")
def table1():
    return cr826.table1()


def test_table1_closed_loop_poles_are_eq64s(table1):
    """Eq. (64): (s + 11.07)(s^2 + 3.93 s + 7.22), from Table 1's mu's, K_A = 2, K_R = 0.4
    and K_c = 15 through lvstab's closed loop."""
    ref = READINGS["table1"]
    assert printed(table1["real_pole"], ref["real_pole"])
    assert printed(table1["quadratic"][0], ref["quadratic"][0])
    assert printed(table1["quadratic"][1], ref["quadratic"][1])
    assert printed(table1["a"], ref["a"]) and printed(table1["b"], ref["b"])


def test_table1_gust_response_is_eq65s(table1):
    """Eq. (65) rebuilt from lvstab's rigid pair (a, b) and c = -mu_alpha: the step's
    peak, its time and the final value as printed, "about a 25-percent overshoot"; the
    exact response of S = 1/(1 + L) (lvstab's own, from its poles and L) overshoots by
    the same share, to a final value of S(0) = -mu_alpha / (K_A mu_c - mu_alpha)."""
    ref = READINGS["table1"]
    assert printed(table1["peak"], ref["peak"])
    assert printed(table1["peak_time"], ref["peak_time"])
    assert printed(table1["final"], ref["final"])
    exact = table1["exact"]
    assert exact["y0"] == pytest.approx(1.0, abs=1e-6)  # every pole of S counted
    assert exact["final"] == pytest.approx(-3.75 / (2 * 4.54 - 3.75), rel=1e-9)
    for overshoot in (table1["overshoot"], exact["overshoot"]):
        assert overshoot == pytest.approx(ref["overshoot"], abs=0.01)


def test_table1_exact_gust_response_against_scipy(table1):
    """lvstab's step of S against SciPy's step of Eq. (64) as printed (its coefficients
    rounded to 3-4 digits: 1e-3 of the unit step)."""
    import scipy.signal

    num = np.polymul([1.0, 0.0, -3.75], [1.0, 15.0])
    den = np.polymul([1.0, 11.07], [1.0, 3.93, 7.22])
    t = table1["exact"]["t"]
    _, y = scipy.signal.step((num, den), T=t)
    assert np.abs(y - table1["exact"]["y"]).max() < 1e-3


def test_appendix_a_mu_from_the_physical_quantities():
    """A.1: mu_c = T_c l_c / I and mu_alpha = L_alpha l_alpha / I from the printed
    quantities agree with the printed mu's at 0.5 and 72 s; at 152 s mu_c does and
    mu_alpha does not (0.112 against 0.19: the example files take the printed one,
    which Fig. 30's analysis uses)."""
    for row in READINGS["appendix_A"]["rigid"]:
        p = FlightPointSpec(time=row["time"], inertia=row["inertia"], thrust=row["thrust"],
                            arm_control=row["arm_control"],
                            normal_force_slope=row["normal_force_slope"],
                            arm_alpha=row["arm_alpha"])
        mu_alpha, mu_c = p.mu
        assert printed(mu_c, row["mu_c"])
        if row["time"] < 100:
            assert printed(mu_alpha, row["mu_alpha"])
        else:
            assert mu_alpha == pytest.approx(0.1116, abs=1e-4) and row["mu_alpha"] == 0.19


def test_appendix_a_gain_factors():
    """A.3's A(i) at SN400 and SN966, every mode and time (18 numbers, computed by the
    book from its own M, sigma, T_c and mu_c), from lvstab's plant readings of the
    appendix file (CR-826's sign conventions mapped onto lvstab's): to the printed
    digits, the inputs' own rounding allowed (3 significant digits: 0.5 % of A - 1)."""
    ref = READINGS["appendix_A"]
    for station in ("SN400", "SN966"):
        for i, t in enumerate(ref["times"]):
            book = cr826.example("appendix", None)
            book = type(book)(book.spec.model_copy(update={"control": book.spec.control
                                                          .model_copy(update={
                                                              "rate_gyro": station})}))
            n = book.numbers(np.array([t]))
            r = book.readings(n)
            G, S = r.G[0, :, 0].numpy(), r.sensors[0, 1].numpy()
            for mode in range(3):
                A = 1 + G[2 + mode] * S[2 + mode] / (G[1] * S[1])
                printed_A = ref[station][mode][i]
                half_unit = 0.5 * 10.0 ** -len(repr(printed_A).split(".")[1])
                assert abs(A - printed_A) <= 0.005 * abs(A - 1) + half_unit, (station, t, mode)


def _case(name: str, values=None) -> dict:
    ref = READINGS["cases"][name]
    return cr826.case(name, values, marks={k: list(v) for k, v in ref["points"].items()})


@pytest.fixture(scope="module")
def cases():
    out = {name: _case(name) for name in "abcd"}
    out["c, Fig. 31's slope"] = _case("c", FIG31_SLOPE)
    return out


def _close(ours: dict, ref: dict, tol: float = 1.0) -> list:
    """The labelled points farther than ``tol`` from lvstab's branch at that gain."""
    return [(branch, g, ours[branch][float(g)], xy) for branch, pts in ref.items()
            for g, xy in pts.items()
            if abs(complex(*ours[branch][float(g)]) - complex(*xy)) > tol]


def test_case_verdicts(cases):
    """p. 67: A stable, B "unsatisfactory" (the bending pole departs into the right
    half plane: unstable at every gain), C and D stabilised by the double lag; at the
    book's K_A = 1.8."""
    for name in "abcd":
        assert cases[name]["stable"] == (READINGS["cases"][name]["verdict"] == "stable")
    b = cases["b"]
    assert any(c["branch"] == "bending 1" and c["direction"] == "unstable_at_start"
               for c in b["crossings"])
    assert not any(c["branch"] == "bending 1" and c["direction"] == "into_lhp"
                   for c in b["crossings"])


def test_case_labelled_points(cases):
    """Every labelled gain's pole on Figs. 29, 30 and 32 and on Fig. 31 with Fig. 31's
    own slope (its zeros at +-20.2 on the real axis: sigma = 0.040 at SN400, not Table
    A.3's 0.0044) within 1.0/s of the figure; with the table's slope Fig. 31 is not
    reproduced (four of its seven points are off by more)."""
    ref = READINGS["cases"]
    for name in ("a", "b", "d"):
        assert _close(cases[name]["points"], ref[name]["points"]) == [], name
    assert _close(cases["c, Fig. 31's slope"]["points"], ref["c"]["points"]) == []
    assert len(_close(cases["c"]["points"], ref["c"]["points"])) >= 4


def test_case_zeros(cases):
    """The bending pole-zero pair's zeros: A 9.9i and B 18.5i as drawn, D +-50 on the
    real axis (A < 0); C: the table's slope puts them at +-21.2i, the figure draws them at
    +-20.2 on the real axis, which its slope 0.040 gives."""
    z = {k: np.sort_complex(v["zeros"])[-1] for k, v in cases.items()}
    assert abs(z["a"].imag - 9.9) < 0.1 and abs(z["a"].real) < 1e-9
    assert abs(z["b"].imag - 18.5) < 0.1
    assert abs(z["d"].real - READINGS["cases"]["d"]["zeros"]) < 0.5 and abs(z["d"].imag) < 1e-9
    assert abs(z["c"].imag - 21.25) < 0.01
    assert abs(z["c, Fig. 31's slope"].real - READINGS["cases"]["c"]["zeros"]) < 0.05


def _crossing(case: dict, branch: str, direction: str) -> dict:
    found = [c for c in case["crossings"] if c["branch"] == branch
             and c["direction"] == direction]
    assert len(found) == 1, (branch, direction, case["crossings"])
    return found[0]


def test_case_crossing_gains(cases):
    """The gains where a branch crosses the imaginary axis: A's rigid branch into the
    left half plane at 0.86 (0.90 on Fig. 29), D's into the right at 3.705 (3.7), at the
    figures' frequencies; A's bending branch and C's (Fig. 31's slope) cross on the same
    branch and direction as drawn but at higher gains (6.79 against 4.4, 4.47 against
    3.9: docs/validation.md)."""
    a_rigid = _crossing(cases["a"], "rigid", "into_lhp")
    assert a_rigid["gain"] == pytest.approx(0.90, rel=0.10)
    assert a_rigid["frequency"] == pytest.approx(1.25, abs=0.2)
    d = _crossing(cases["d"], "rigid", "into_rhp")
    assert d["gain"] == pytest.approx(3.7, rel=0.10)
    assert d["frequency"] == pytest.approx(12.0, abs=0.5)
    a_bend = _crossing(cases["a"], "bending 1", "into_rhp")
    assert 6.5 < a_bend["gain"] < 7.0
    c_bend = [c for c in cases["c, Fig. 31's slope"]["crossings"]
              if c["direction"] == "into_rhp"]
    assert len(c_bend) == 1 and 4.3 < c_bend[0]["gain"] < 4.6
    assert c_bend[0]["frequency"] == pytest.approx(12.8, abs=1.0)


def test_footnote_gain_margin_and_phase_margins(cases):
    """p. 67: "With K_A = 1.8, the gain margin is on the order of 6 db" (cases C, D: the
    margins engine's rigid gain margins, the nearer of the lower and upper); D's phase
    margin "about 85 degrees" is the bending mode's (phase stabilised: its crossover at
    40 rad/s). The locus and the margins are independent (eigenvalues against the
    frequency response): D's upper margin is its crossing gain over 1.8."""
    for name in ("c", "d"):
        m = cases[name]["margins"]
        near = min(abs(m["rigid_gain_margin_low_db"][0] or np.inf),
                   abs(m["rigid_gain_margin_high_db"][0] or np.inf))
        assert near == pytest.approx(READINGS["footnote"]["gain_margin_db"], abs=1.0)
    d = cases["d"]
    crossing = _crossing(d, "rigid", "into_rhp")["gain"]
    assert d["margins"]["rigid_gain_margin_high_db"][0] == pytest.approx(
        20 * np.log10(crossing / 1.8), abs=1e-4)
    bending = d["margins"]["bending"][0]
    assert bending["kind"][0] == "phase"
    assert bending["margin"][0] == pytest.approx(READINGS["cases"]["d"]["phase_margin"], abs=5)
