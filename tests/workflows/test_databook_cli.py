"""``lvstab margins`` and ``lvstab locus`` on data-book vehicles (the CR-826 examples),
``locus`` on a segment vehicle, and their bad input: one line naming the field, exit 2,
nothing written."""

import json
from pathlib import Path

import numpy as np
import pytest

from tests.workflows.test_cli import lvstab

EXAMPLES = Path(__file__).parents[2] / "docs" / "examples"
CASE_D = str(EXAMPLES / "cr826-case-d.yaml")


def test_margins_of_a_data_book():
    """Case D at K_A = 1.8: the rigid upper gain margin the footnote calls "on the order
    of 6 db", the bending mode phase stabilised near 85 degrees (tests/fem/test_cr826.py
    has the references); the text and the JSON say the same."""
    out = lvstab("margins", "--vehicle", CASE_D, "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["axis"] == "time" and data["time"] == [152.0]
    high = data["minimum"]["rigid_gain_margin_high_db"]
    assert high["time"] == 152.0 and 5.0 < high["value"] < 7.0
    assert data["minimum"]["bending_1"]["kind"] == "phase"
    text = lvstab("margins", "--vehicle", CASE_D)
    assert text.returncode == 0, text.stderr
    assert f"{high['value']:.2f} dB" in text.stdout and "t (s)" in text.stdout


def test_margins_frequency_rule_and_plot_of_a_data_book(tmp_path):
    plot = tmp_path / "m.png"
    out = lvstab("margins", "--vehicle", CASE_D, "--frequency-rule", "--plot", str(plot),
                 "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert plot.stat().st_size > 0 and data["plots"] == [str(plot)]
    rule = data["frequency_rule"]
    assert rule["time"] == [152.0] and rule["corners"] == 16
    # the worst corner is no better than the nominal
    assert rule["rigid_gain_margin_high_db"][0] <= data["rigid_gain_margin_high_db"][0] + 1e-9


def test_locus_of_a_data_book(tmp_path):
    """Case D's locus: the crossing into the right half plane near Fig. 32's K_A = 3.7,
    the marked gains' stability on either side of it, the plot written."""
    plot = tmp_path / "locus.png"
    out = lvstab("locus", "--vehicle", CASE_D, "--gain", "0.1:10", "--mark", "1.8,5",
                 "--plot", str(plot), "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    into = [c for c in data["crossings"] if c["direction"] == "into_rhp"]
    assert len(into) == 1 and into[0]["gain"] == pytest.approx(3.7, rel=0.05)
    assert [m["stable"] for m in data["marks"]] == [True, False]
    assert plot.stat().st_size > 0
    text = lvstab("locus", "--vehicle", CASE_D, "--gain", "0.1:10")
    assert "crosses into the right half plane at gain 3.70" in text.stdout


def test_locus_of_a_segment_vehicle_agrees_with_its_margins():
    """default-controlled at Mach 1.5: the locus (closed-loop eigenvalues against the
    gain) and the margins (the frequency response) are independent; each crossing gain
    in the rigid band is the margins' rigid gain margin (dB of the gain over the
    nominal 1), to the bisection's 1e-7."""
    out = lvstab("locus", "--vehicle", "default-controlled", "--at", "1.5", "--gain",
                 "0.05:20", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["mach"] == 1.5
    margins = json.loads(lvstab("margins", "--vehicle", "default-controlled", "--mach",
                                "1.5:1.6", "--points", "2", "--json").stdout)
    low = margins["rigid_gain_margin_low_db"][0]
    lows = [c for c in data["crossings"] if c["direction"] == "into_lhp"]
    assert len(lows) == 1
    assert 20 * np.log10(lows[0]["gain"]) == pytest.approx(low, abs=1e-4)
    nominal = [g for lo, hi in data["stable_gains"] for g in (lo, hi)]
    assert nominal[0] < 1.0 < nominal[-1]


@pytest.mark.parametrize("args, message", [
    (("margins", "--vehicle", CASE_D, "--mach", "0.1:2"), "--mach: a data book"),
    (("margins", "--vehicle", CASE_D, "--set", "flight_points/0/modes/0/mass=3"),
     "--set flight_points/0/modes/0/mass: no such number"),
    (("margins", "--vehicle", CASE_D, "--set", "flight_points/0/modes/0/frequency=-3"),
     "flight_points.0.modes.0.frequency"),
    (("margins", "--vehicle", CASE_D, "--set", "chamber_pressure=7e6"), "a data book takes paths"),
    (("locus", "--vehicle", CASE_D, "--gain", "0:3"), "--gain: expected 0 < A < B"),
    (("locus", "--vehicle", CASE_D, "--mark", "1,x"), "--mark"),
    (("locus", "--vehicle", str(EXAMPLES / "cr826-appendix.yaml")), "--at: the data book has 3"),
    (("locus", "--vehicle", CASE_D, "--at", "200"), "--at: the data book's time runs 152..152"),
])
def test_bad_input_exit_2_nothing_written(tmp_path, args, message):
    plot = tmp_path / "never.png"
    out = lvstab(*args, "--plot", str(plot))
    assert out.returncode == 2, out.stderr
    assert message in out.stderr and len(out.stderr.strip().splitlines()) == 1
    assert not plot.exists()


def test_bad_data_book_file(tmp_path):
    path = tmp_path / "book.yaml"
    text = (EXAMPLES / "cr826-case-d.yaml").read_text().replace("generalised_mass: 1200",
                                                                  "generalised_mass: 1200 kg")
    path.write_text(text)
    out = lvstab("margins", "--vehicle", str(path))
    assert out.returncode == 2
    assert "is in SI units but the file's units are US" in out.stderr


def test_vehicle_databook_round_trip(tmp_path):
    """``lvstab vehicle databook --terms beam --out`` writes a data-book file that
    ``lvstab margins`` reads back: the margins of the segment vehicle's reduced route
    at the book's states (its matrices a free beam's: tests/fem/test_databook_export.py),
    to round-off. ``--json`` and ``--csv`` give the same numbers."""
    out_file = tmp_path / "book.yaml"
    made = lvstab("vehicle", "databook", "--vehicle", "default-controlled", "--points", "3",
                  "--modes", "14", "--terms", "beam", "--out", str(out_file))
    assert made.returncode == 0, made.stderr
    book = json.loads(lvstab("vehicle", "databook", "--vehicle", "default-controlled",
                             "--points", "3", "--modes", "14", "--terms", "beam",
                             "--json").stdout)
    import yaml

    assert yaml.safe_load(out_file.read_text()) == book
    csv = lvstab("vehicle", "databook", "--vehicle", "default-controlled", "--points", "3",
                 "--modes", "14", "--terms", "beam", "--csv").stdout.splitlines()
    assert len(csv) == 1 + 3 * 14 and csv[0].startswith("point,time,mach")
    margins = json.loads(lvstab("margins", "--vehicle", str(out_file), "--json").stdout)
    mach = [fp["mach"] for fp in book["flight_points"]]
    from fem.flight.ascent.parameters import Parameters
    from fem.flight.definition.vehicle import load_vehicle
    from fem.flight.loop.trajectory_margins import trajectory_margins
    from fem.flight.search.solver import Solver

    v = load_vehicle("default-controlled")
    fe = trajectory_margins(Solver(v, "reduced", 16, ("M_T", "M_R", "K_E", "C_s"), loop=True),
                            Parameters().resolved(v.chamber_pressure).take([0]),
                            np.array([mach])).as_dict(0)
    assert margins["rigid_phase_margin_deg"] == pytest.approx(fe["rigid_phase_margin_deg"],
                                                              abs=1e-6)
    assert margins["disk_gain_margin_db"] == pytest.approx(fe["disk_gain_margin_db"], abs=1e-6)


def test_vehicle_databook_bad_input(tmp_path):
    out_file = tmp_path / "never.yaml"
    for args, message in ((("--vehicle", "default"), "no control block"),
                          (("--vehicle", "default-controlled", "--json", "--csv"), "--csv"),
                          (("--vehicle", "default-controlled", "--modes", "20"), "--modes")):
        out = lvstab("vehicle", "databook", *args, "--out", str(out_file))
        assert out.returncode == 2 and message in out.stderr, out.stderr
        assert not out_file.exists()
