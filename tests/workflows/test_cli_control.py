"""The attitude loop end to end: lvstab margins, sweep on a controlled vehicle, a
campaign's margin columns and probabilities, and the refusals."""

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from tests.workflows.test_cli import lvstab
from tests.workflows.test_cli_vehicle import is_png

pytestmark = pytest.mark.xdist_group("control-cli")
ROOT = Path(__file__).parents[2]


def refused(capsys, *args: str) -> str:
    """``lvstab ARGS`` in this process (the refusals need no fresh interpreter: 3 s of
    imports each): exit code 2 and one line on standard error, returned."""
    from workflows.cli import main

    code = main(list(args))
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1, (code, err)
    return err


def run(*args: str) -> dict:
    """``lvstab ARGS --json`` in this process (no fresh interpreter's imports): its JSON."""
    import contextlib
    import io

    from workflows.cli import main

    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        assert main([*args, "--json"]) == 0
    return json.loads(stdout.getvalue())


@pytest.fixture(scope="module")
def margins(tmp_path_factory):
    out = tmp_path_factory.mktemp("margins")
    return run("margins", "--vehicle", "default-controlled", "--points", "40",
               "--station-sweep", "rate_gyro=2:38:7", "--frequency-rule",
               "--plot", str(out / "m.png")), out


def test_the_built_in_controlled_vehicle_meets_its_requirements(margins):
    """The design claim of docs/control.md: along the whole trajectory every margin of
    default-controlled meets the requirements, and the closed loop has no onset."""
    data, _ = margins
    r, worst = data["requirements"], data["minimum"]
    assert data["closed_loop_onset"]["censored"]
    assert all(data["closed_loop_stable"])
    assert worst["rigid_gain_margin_low_db"]["value"] <= -r["rigid_gain_db"]
    high = worst["rigid_gain_margin_high_db"]["value"]
    assert high is None or high >= r["rigid_gain_db"]
    assert worst["rigid_phase_margin_deg"]["value"] >= r["rigid_phase_deg"]
    for k in range(1, 5):
        b = worst[f"bending_{k}"]
        need = r["bending_gain_db"] if b["kind"] == "gain" else r["bending_phase_deg"]
        assert b["value"] >= need, (k, b)
    assert len(data["mach"]) == 40 and len(data["bending"][0]["peak_db"]) == 40
    # the closed-loop rigid pair at lift-off near its design, omega_c = 2, zeta_c = 0.9
    # (the 50 rad/s actuator and the bending modes move it by some 7 %; in the rigid
    # limit, tests/fem/test_control.py, by under 2 %)
    pole = complex(*data["rigid_poles"][0])
    target = 2.0 * (-0.9 + 1j * np.sqrt(1 - 0.81))
    assert abs(pole - target) < 0.1 * abs(target)
    assert {"rigid_poles", "disk_gain_margin_db", "rigid_gain_margin_high_db"} <= set(data)


def test_the_placement_sweep_marks_the_slope_nodes_and_the_plots_exist(margins):
    """The first bending mode's slope changes sign once (near mid-length, 20.3 m), the
    second's twice; a gyro there cannot phase-stabilise the first mode, one at 14 m
    can (the design). Three plots written."""
    data, out = margins
    sweep = data["station_sweep"]
    nodes = {n["mode"]: n["stations"] for n in sweep["slope_sign_changes"]}
    assert len(nodes[1]) == 1 and 19 < nodes[1][0] < 22 and len(nodes[2]) == 2
    first = sweep["bending"][0]
    stations = np.array(sweep["stations"])
    assert first["meets"][int(np.argmin(np.abs(stations - 14)))]
    assert not first["meets"][int(np.argmin(np.abs(stations - 20)))]
    for path in data["plots"]:
        assert is_png(out / path.split("/")[-1])
    assert data["frequency_rule"]["corners"] == 16
    assert set(data["frequency_rule"]["meets"]) >= {"rigid_phase", "bending_1"}


def test_the_sweep_of_a_controlled_vehicle_is_the_closed_loop():
    """``lvstab sweep`` tracks the closed-loop poles with labelled branches; a loop gain
    of 0.3 lets the rigid body go (its onset named by its branch)."""
    data = run("sweep", "--vehicle", "default-controlled", "--method", "reduced",
               "--points", "31", "--set", "control/gain_scale=0.3")
    assert data["closed_loop"] and data["loop_branch"] == "rigid"
    assert not data["onset"]["censored"] and data["onset"]["mach"] < 0.9
    kinds = {b["kind"] for b in data["branches"]}
    assert {"rigid", "actuator", "bending"} <= kinds


@pytest.mark.parametrize(("args", "message"), [
    (["--set", "control/rate_gyro=55"], "control.rate_gyro: expected a station 0..40"),
    (["--set", "control/actuator/omega=0"], "actuator/omega"),
    (["--set", "control/gain_scale=-1"], "gain_scale"),
])
def test_bad_control_numbers_are_refused(tmp_path, capsys, args, message):
    plot = tmp_path / "m.png"
    err = refused(capsys, "margins", "--vehicle", "default-controlled", "--plot", str(plot),
                  *args)
    assert message in err
    assert not plot.exists()


def test_an_unstable_filter_and_a_loop_unstable_everywhere_are_refused(tmp_path, capsys):
    from fem.flight.definition.spec import default_controlled_spec

    data = default_controlled_spec().model_dump(mode="json")
    data["control"]["filters"] = [{"type": "lowpass", "omega": 60.0, "zeta": -0.2}]
    bad = tmp_path / "unstable-filter.yaml"
    bad.write_text(json.dumps(data))
    err = refused(capsys, "margins", "--vehicle", str(bad))
    assert "filters" in err and "zeta" in err
    data["control"]["filters"] = []
    data["control"]["gains"] = {"K_p": -2.0, "K_d": -0.2}  # positive feedback
    wrong = tmp_path / "wrong-sign.yaml"
    wrong.write_text(json.dumps(data))
    err = refused(capsys, "margins", "--vehicle", str(wrong), "--plot", str(tmp_path / "w.png"))
    assert "unstable at every flight state" in err
    assert not (tmp_path / "w.png").exists()
    assert "no control block" in refused(capsys, "margins")  # the default has no loop


def test_a_chunk_of_a_controlled_campaign_records_its_margins():
    """The campaign task on a controlled vehicle: the closed-loop onset's branch and the
    worst margins per sample, the same numbers as ``vehicle_margins`` of that sample
    alone on the same flight states (batch and fleet: round-off, 1e-9)."""
    from fem.flight.ascent.variants import with_values
    from fem.flight.definition.spec import default_controlled_spec
    from fem.flight.definition.vehicle import Vehicle
    from fem.flight.studies.margin_studies import vehicle_margins
    from workflows.campaigns.columns import CONTROL_COLUMNS
    from workflows.campaigns.evaluate import evaluate_chunk
    from workflows.campaigns.lifecycle import margin_probabilities
    from workflows.campaigns.task import TaskSettings

    spec = default_controlled_spec()
    samples = pd.DataFrame({"sample": np.arange(3), "stiffness_scale": [1.0, 0.95, 1.05],
                            "control/rate_gyro": [10.0, 14.0, 19.0]})
    settings = TaskSettings(margin_points=12, variants={"paths": ["control/rate_gyro"],
                                                        "scaled": [], "field": None})
    frame = evaluate_chunk(spec.model_dump(mode="json"), settings, {"min": 0.05, "max": 2.8},
                           samples)
    assert set(CONTROL_COLUMNS) <= set(frame.columns)
    from fem.flight.ascent.parameters import Parameters

    alone = vehicle_margins(with_values(Vehicle(spec), {"control/rate_gyro": 19.0}),
                            Parameters(stiffness_scale=[1.05]), points=12)
    row = frame.iloc[2]
    assert row["rigid_phase_margin_deg"] == pytest.approx(
        alone["minimum"]["rigid_phase_margin_deg"]["value"], rel=1e-9)
    assert row["rigid_gain_margin_low_db"] == pytest.approx(
        alone["minimum"]["rigid_gain_margin_low_db"]["value"], rel=1e-9)
    p = margin_probabilities(frame, spec.control.requirements.model_dump(), 0.9)
    assert p["events"]["any"]["n"] == 3
    assert p["events"]["any"]["failures"] >= p["events"]["bending_1"]["failures"]


def test_a_bad_draw_in_a_controlled_chunk_fails_alone():
    """A sample of a controlled campaign that the kernel refuses (a stiffness scale
    below zero, which a normal distribution can draw) is stored failed with its reason
    and no margins; its chunk's other samples get theirs (before, the margins resolved
    the whole chunk's parameters and the chunk, and with it the campaign, stopped)."""
    from fem.flight.definition.spec import default_controlled_spec
    from workflows.campaigns.evaluate import evaluate_chunk
    from workflows.campaigns.task import TaskSettings

    samples = pd.DataFrame({"sample": np.arange(3), "stiffness_scale": [1.0, -1.0, 1.05]})
    frame = evaluate_chunk(default_controlled_spec().model_dump(mode="json"),
                           TaskSettings(margin_points=6), {"min": 0.05, "max": 2.8}, samples)
    assert frame["status"].tolist() == ["ok", "failed", "ok"]
    assert "stiffness_scale" in frame["message"].iloc[1]
    margins = frame["rigid_phase_margin_deg"].to_numpy()
    assert np.isnan(margins[1]) and np.isfinite(margins[[0, 2]]).all()


@pytest.mark.parametrize("structure", [False, True])
def test_the_margins_from_the_searchs_flights_are_their_own(monkeypatch, structure):
    """A chunk's margins read the onset search's kernel and trajectories
    (``Onset.flights``): no trajectory integrated again, and the same margins as the
    samples get from a kernel and flights built afresh, with a sample the search
    refused (a negative stiffness: NaN) between the others; with each sample's own
    structure too (its own basis and parts, which the search's kernel holds for every
    sample: round-off, 1e-9)."""
    from fem.flight.ascent.parameters import Parameters
    from fem.flight.ascent.trajectory import Trajectories
    from fem.flight.ascent.variants import Variants
    from fem.flight.definition.spec import default_controlled_spec
    from fem.flight.definition.vehicle import Vehicle
    from fem.flight.search.onset import onset_mach
    from workflows.campaigns.evaluate import margin_minima
    from workflows.campaigns.task import TaskSettings

    vehicle = Vehicle(default_controlled_spec())
    draws = {"control/rate_gyro": np.array([12.0, 14.0, 17.0])}
    if structure:
        draws["segments/nose cone */mass_per_length"] = np.array([1.2, 1.0, 0.9])
    params = Parameters(stiffness_scale=[1.0, -1.0, 1.05],
                        variants=Variants(draws, frozenset(draws) - {"control/rate_gyro"}))
    onset = onset_mach(vehicle, params, loop=True, keep_flights=True)
    assert onset_mach(vehicle, params, loop=True).flights is None  # kept only when asked
    ok = onset.status == "ok"
    assert ok.tolist() == [True, False, True]
    settings, mach = TaskSettings(margin_points=6), {"min": 0.05, "max": 2.8}
    integrations = []
    solve = Trajectories._solve
    monkeypatch.setattr(Trajectories, "_solve",
                        lambda self, *a: integrations.append(1) or solve(self, *a))
    shared = margin_minima(vehicle, params, ok, mach, settings, flights=onset.flights)
    assert integrations == []
    own = margin_minima(vehicle, params, ok, mach, settings)
    assert integrations == [1]
    for name, values in own.items():
        assert np.isnan(values[1]) and np.isnan(shared[name][1])
        np.testing.assert_allclose(shared[name], values, rtol=1e-9, err_msg=name)
    assert np.isfinite(own["rigid_phase_margin_deg"][[0, 2]]).all()


CONTROLLED_CAMPAIGN = """\
vehicle: default-controlled
parameters:
  stiffness_scale: {dist: normal, mean: 1.0, std: 0.05}
  control/rate_gyro: {dist: normal, mean: 14.0, std: 1.0}
  control/actuator/omega: {dist: normal, mean: 50.0, std: 5.0}
design: {method: lhs, samples: 64, seed: 2026}
"""


@pytest.mark.slow  # a cluster and 16 FE runs: 26 s (make test-slow)
def test_form_on_a_margin_finds_the_vehicle_on_its_requirement(tmp_path):
    """``lvstab reliability --target rigid_phase_margin_deg --limit 30``: FORM's design
    point is a vehicle whose worst rigid phase margin is 30 deg (the search converged:
    within 0.01 deg, the margins' own bisection being far finer), reached by a slower
    actuator."""
    from fem.flight.definition.spec import default_controlled_spec
    from workflows.campaigns.evaluate import evaluate_chunk
    from workflows.campaigns.task import TaskSettings

    config = tmp_path / "controlled.yaml"
    config.write_text(CONTROLLED_CAMPAIGN)
    done = lvstab("reliability", str(config), "--method", "form", "--target",
                  "rigid_phase_margin_deg", "--limit", "30", "--json")
    assert done.returncode == 0, done.stderr
    r = json.loads(done.stdout)
    assert r["target"] == "rigid_phase_margin_deg" and 0 < r["beta"] < 4
    x = r["design_point"]
    assert x["control/actuator/omega"] < 50 and abs(r["importance"]["control/actuator/omega"]) > 0.5
    samples = pd.DataFrame({"sample": [0], **{k: [v] for k, v in x.items()}})
    frame = evaluate_chunk(default_controlled_spec().model_dump(mode="json"),
                           TaskSettings(variants={"paths": ["control/rate_gyro",
                                                            "control/actuator/omega"],
                                                  "scaled": [], "field": None}),
                           {"min": 0.05, "max": 2.8}, samples)
    assert frame["rigid_phase_margin_deg"].iloc[0] == pytest.approx(30.0, abs=0.01)


def test_a_margin_limit_state_is_refused_on_one_line_before_any_cluster(tmp_path, capsys):
    config = tmp_path / "controlled.yaml"
    config.write_text(CONTROLLED_CAMPAIGN)
    for args, message in ((["--target", "rigid_phase_margin_deg"], "give both"),
                          (["--target", "phase", "--limit", "30"], "--target: expected one of")):
        assert message in refused(capsys, "reliability", str(config), "--method", "form", *args)
    # the built-in campaign's vehicle has no loop
    assert "no control block" in refused(capsys, "reliability", "--method", "form", "--target",
                                         "rigid_phase_margin_deg", "--limit", "30")


@pytest.mark.slow  # a campaign and its report: 40 s (make test-slow)
def test_the_report_of_a_controlled_campaign(tmp_path):
    """``lvstab report`` on a controlled campaign writes the flight-control page: every
    number on it is the summary's (the open-loop report's rule), the events' table has
    every event, the figures are PNGs, and the headline is the union's probability."""
    import re

    from tests.workflows.test_campaign_report import parse, shown, value_at

    config = tmp_path / "controlled.yaml"
    config.write_text(CONTROLLED_CAMPAIGN.replace("samples: 64", "samples: 24"))
    out = tmp_path / "run"
    done = lvstab("campaign", "run", str(config), "--out", str(out))
    assert done.returncode == 0, done.stderr
    done = lvstab("report", str(out))
    assert done.returncode == 0, done.stderr
    page = out / "report" / "index.html"
    summary = json.loads((out / "report" / "summary.json").read_text())
    p = parse(page)
    for key, value, text in p.numbers:
        assert json.loads(value) == value_at(summary, key), key
        assert text == shown(key, value_at(summary, key)), key
    keys = {k for k, _, _ in p.numbers}
    assert "campaign.control.events.any.p" in keys
    events = summary["campaign"]["control"]["events"]
    assert {f"campaign.control.events.{e}.p" for e in events} <= keys
    rest = re.sub(r"config hash \S+", "", " ".join(p.text))
    assert re.findall(r"\d+\.\d+", rest) == []
    for name in ("margins", "nichols", "placement", "margin-distributions"):
        assert is_png(out / "report" / f"{name}.png")


def test_the_flight_control_page_renders_every_key_it_names():
    """The template against a summary of the shape ``build_control`` writes (every key
    it names must exist: the renderer is strict), each number shown by the shared rule."""
    from workflows.reports.page import render

    event = {"failures": 3, "n": 40, "p": 0.075, "ci95": [0.0157, 0.2039]}
    s = {"inputs": {"vehicle": "v", "design": "lhs", "samples": 40, "seed": 1,
                    "mach": [0.05, 2.8], "m_req": 0.9, "config_hash": "abc",
                    "parameters": {"control/rate_gyro": {"dist": "uniform", "low": 8.0,
                                                         "high": 20.0}}},
         "campaign": {"m_req": 0.9, "control": {"events": {"bending_1": event, "any": event}}},
         "nominal": {"closed_loop_onset": {"censored": True, "mach": 2.8},
                     "minimum": {"rigid_phase_margin_deg": {"value": 34.78, "mach": 2.8},
                                 "rigid_gain_margin_high_db": {"value": None, "mach": None},
                                 "bending_1": {"value": 37.4, "kind": "phase", "mach": 0.05}}},
         "nichols_mach": 1.2, "frequency_rule": {"rule": {"first": 0.1, "higher": 0.2},
                                                 "corners": 16,
                                                 "meets": {"bending_1": False}}}
    html = render(s, "control.html.j2")
    assert 'data-key="campaign.control.events.any.p"' in html and ">0.0750<" in html
    assert "no crossover" in html and "(phase stabilised)" in html


def test_the_union_of_events_fails_where_any_of_them_does():
    """``--event``: the union's ``g`` is the least of the events' from one FE call per
    row, so it fails exactly where the onset is below ``m_req`` or a margin below its
    requirement (the lower gain margin: above), as the result columns say directly."""
    from workflows.campaigns.api import evaluate
    from workflows.campaigns.config import load_campaign
    from workflows.studies.limit_states import (
        FiniteElementOnsets,
        event_values,
        parse_events,
        union_limit_state,
    )

    config, base = load_campaign(ROOT / "benchmarks" / "two-region.yaml")
    events = parse_events(["rigid_phase_margin_deg=30", "rigid_gain_margin_low_db=-6",
                           "bending_1_margin_ratio=1.2"])
    x = np.array([[1.0, 14.0, 50.0], [1.05, 12.0, 45.0], [1.0, 14.0, 18.0],
                  [1.0, 21.5, 40.0]])  # two safe, a slow actuator, the gyro aft
    onsets = FiniteElementOnsets(config, None, base=base, margins=True)
    g = union_limit_state(onsets, 2.0, events)
    union = g(config.space.to_standard_normal(x))
    rows = evaluate(pd.DataFrame(x, columns=config.names), campaign=config,
                    outputs=["margins"])
    onset = np.where(rows["censored"], np.inf, rows["onset_mach"])
    fails = ((onset < 2.0) | (rows["rigid_phase_margin_deg"] < 30)
             | (rows["rigid_gain_margin_low_db"] > -6)
             | (rows["bending_1_margin_ratio"] < 1.2)).to_numpy()
    assert fails.any() and not fails.all()  # the points reach both sides
    np.testing.assert_array_equal(union < 0, fails)
    each = event_values(onsets(x), 2.0, events)
    np.testing.assert_allclose(union, each.min(axis=1))


@pytest.mark.parametrize("item, message", [
    ("phase=30", "--event: expected NAME=LIMIT with NAME one of"),
    ("rigid_phase_margin_deg", "--event: expected NAME=LIMIT"),
    ("rigid_phase_margin_deg=abc", "--event: expected NAME=LIMIT"),
])
def test_bad_events_are_refused_on_one_line(tmp_path, capsys, item, message):
    config = tmp_path / "controlled.yaml"
    config.write_text(CONTROLLED_CAMPAIGN)
    assert message in refused(capsys, "reliability", str(config), "--event", item)
    assert "no control block" in refused(capsys, "reliability", "--event",
                                         "rigid_phase_margin_deg=30")


@pytest.mark.slow  # a cluster, FORM on each event and on the union: a minute
def test_form_on_each_event_and_the_system(tmp_path):
    """``lvstab reliability --method form --event rigid_phase_margin_deg=30``: a FORM
    result per event (the onset's and the margin's), the system estimate over the
    distinct design points at least the largest event's and at most their sum
    (Ditlevsen's bounds between), and the margin's design point on its requirement."""
    config = tmp_path / "controlled.yaml"
    config.write_text(CONTROLLED_CAMPAIGN)
    done = lvstab("reliability", str(config), "--method", "form", "--event",
                  "rigid_phase_margin_deg=30", "--json")
    assert done.returncode == 0, done.stderr
    r = json.loads(done.stdout)
    assert [e["event"] for e in r["events"]] == ["onset_mach", "rigid_phase_margin_deg"]
    margin = r["events"][1]
    assert margin["converged"] and margin["limit"] == 30
    p = [e["p_failure"] for e in r["events"] if e["converged"]]
    s = r["system"]
    assert max(p) * (1 - 1e-9) <= s["p_failure"] <= sum(p) * (1 + 1e-9)
    assert s["bounds"][0] * (1 - 1e-9) <= s["p_failure"] <= s["bounds"][1] * (1 + 1e-9)
    from workflows.campaigns.api import evaluate

    x = margin["design_point"]
    row = evaluate(pd.DataFrame({k: [v] for k, v in x.items()}), campaign=str(config),
                   outputs=["margins"])
    assert row["rigid_phase_margin_deg"].iloc[0] == pytest.approx(30.0, abs=0.01)


def test_the_margins_text_gives_each_json_minimum_in_its_unit():
    """``lvstab margins`` as text and as JSON on the same vehicle (CR-826 case A): every
    row of the text table is the JSON minimum in the unit it prints, dB and degrees to
    the two decimals shown, the delay margin (JSON: seconds) in milliseconds to the one
    decimal shown (12.1 ms here: a delay of 0.0121 s, not 12 s)."""
    import re

    args = ["margins", "--vehicle", str(ROOT / "docs/examples/cr826-case-a.yaml")]
    data = run(*args)
    out = lvstab(*args)
    assert out.returncode == 0, out.stderr
    rows = {}
    for line in out.stdout.splitlines():
        found = re.match(r"(\w+)(?: \((?:gain|phase)\))?\s+(-?[\d.]+) (dB|deg|ms)\b", line)
        if found:
            rows[found[1]] = (float(found[2]), found[3])
    for name, m in data["minimum"].items():
        if m["value"] is None:
            assert name not in rows
            continue
        value, unit = rows[name]
        if name == "delay_margin_s":
            assert unit == "ms" and value == pytest.approx(1000 * m["value"], abs=0.05)
        else:
            want = "deg" if name.endswith("deg") or m.get("kind") == "phase" else "dB"
            assert unit == want and value == pytest.approx(m["value"], abs=0.005), name
    assert 0 < data["minimum"]["delay_margin_s"]["value"] < 1  # seconds
    assert "delay_margin_s" in rows


def test_the_margins_show_the_modes_the_vehicle_has_and_each_verdict(capsys):
    """CR-826 case D (one bending mode): the text and the JSON list bending mode 1
    only, and every row says whether it meets its requirement: the rigid phase margin
    19.40 deg against 30 (short by 10.60), the gain margins -20.52 and +6.27 dB
    against 6 (met), the bending mode's 84.3 deg (met); the disk and delay margins
    have no requirement."""
    args = ["margins", "--vehicle", str(ROOT / "docs/examples/cr826-case-d.yaml")]
    data = run(*args)
    m = data["minimum"]
    assert [k for k in m if k.startswith("bending")] == ["bending_1"]
    assert [b["mode"] for b in data["bending"]] == [1]  # the per-state arrays too
    phase = m["rigid_phase_margin_deg"]
    assert phase["requirement"] == 30 and phase["met"] is False
    assert phase["short_by"] == pytest.approx(30 - phase["value"], abs=1e-12)
    assert m["rigid_gain_margin_low_db"]["requirement"] == -6
    assert m["rigid_gain_margin_low_db"]["met"] and m["rigid_gain_margin_high_db"]["met"]
    assert m["bending_1"]["met"] and m["bending_1"]["short_by"] is None
    assert m["disk_gain_margin_db"]["met"] is None and m["delay_margin_s"]["met"] is None
    text = lvstab(*args).stdout
    assert "bending_2" not in text
    row = next(line for line in text.splitlines() if line.startswith("rigid_phase_margin"))
    assert row.endswith(f"SHORT by {30 - phase['value']:.2f} deg")
    assert next(line for line in text.splitlines()
                if line.startswith("bending_1")).endswith("met")
