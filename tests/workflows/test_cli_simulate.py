"""lvstab simulate end to end: the JSON, the table and the plot, and the refusals."""

import json

import numpy as np
import pandas as pd
import pytest

from tests.workflows.test_cli_control import refused
from tests.workflows.test_cli_vehicle import is_png

pytestmark = pytest.mark.xdist_group("control-cli")


def test_a_controlled_vehicles_response_its_table_and_its_plot(tmp_path, capsys):
    """A 1 degree attitude error at lift-off: the attitude read back at t = 0 is the
    error given (the initial state and the read-out agree), it decays (no divergence),
    the CSV holds every output and coordinate over the window, the plot is a PNG."""
    from workflows.cli import main

    csv, png = tmp_path / "r.csv", tmp_path / "r.png"
    code = main(["simulate", "--vehicle", "default-controlled", "--attitude", "1",
                 "--stations", "20", "--window", "0:3", "--csv", str(csv), "--plot",
                 str(png), "--json"])
    r = json.loads(capsys.readouterr().out)
    assert code == 0 and r["closed"] and r["divergence"]["diverged"] is False
    assert r["peaks"]["attitude"]["value"] == pytest.approx(np.radians(1.0), rel=1e-9)
    assert r["peaks"]["attitude"]["time"] == 0.0
    table = pd.read_csv(csv)
    assert {"t", "mach", "attitude", "gimbal", "moment@20", "q1"} <= set(table.columns)
    assert table["t"].iloc[-1] == pytest.approx(3.0) and len(table) == r["steps"] + 1
    assert abs(table["attitude"].iloc[-1]) < 0.2 * np.radians(1.0)
    assert is_png(png)


@pytest.mark.parametrize(("args", "message"), [
    (["--window", "0:9"], "--window: 0..9 s is outside the burn"),
    (["--gust", "5:1e5:1"], "--gust: 100000 m is longer than the flight"),
    (["--gust", "5:-3:1"], "--gust: expected a length > 0 m"),
    (["--stations", "99"], "--stations: 99 m is off the vehicle"),
    (["--dt", "0.05"], "--dt: 0.05 s is too coarse for the fastest mode kept"),
    (["--mode", "x"], "--mode: expected I=A"),
    (["--mode", "9=1e-3"], "--mode: expected an elastic mode 1..4"),
    (["--wind", "/nonexistent.csv"], "--wind: /nonexistent.csv: expected a CSV file"),
    (["--attitude", "1"], "--attitude/--rate: an open-loop vehicle has no attitude"),
    (["--command", "2"], "--command: an open-loop vehicle takes no attitude command"),
    (["--nodes", "0"], "--nodes: expected a number > 0"),
])
def test_bad_input_is_refused_on_one_line(capsys, args, message):
    err = refused(capsys, "simulate", "--vehicle", "default", *args)
    assert message in err


def test_a_campaigns_time_columns_are_each_samples_own_flight():
    """The chunk's samples flown in one batch give each sample's own flight (the same
    verdict, divergence Mach and peaks as the sample flown alone, to round-off), a
    failed sample's columns empty; a gain five times the law's diverges, the law's
    does not."""
    from fem.flight.ascent.parameters import Parameters
    from fem.flight.ascent.variants import Variants
    from fem.flight.definition.vehicle import load_vehicle
    from workflows.campaigns.evaluate import time_columns
    from workflows.campaigns.task import TaskSettings

    vehicle = load_vehicle("default-controlled")
    gains = np.array([1.0, 5.5, 2.0])
    params = Parameters(variants=Variants(values={"control/gain_scale": gains},
                                          scaled=frozenset({"control/gain_scale"})))
    batch = time_columns(vehicle, params, np.array([True, True, False]), TaskSettings())
    assert batch["time_diverged"].tolist() == [False, True, False]
    assert np.isnan(batch["time_peak_gimbal_deg"][2]) and np.isnan(batch["time_peak_moment"][2])
    for i in (0, 1):
        alone = time_columns(vehicle, params.take([i]), np.array([True]), TaskSettings())
        # the batch's products sum in another order: round-off, grown with the response
        # (the diverged sample's peak is 1e9 times its start: 1e-16 becomes 1e-7)
        rtol = 1e-9 if i == 0 else 1e-6
        for name, values in alone.items():
            if name == "time_diverged":
                assert values[0] == batch[name][i]
            else:
                np.testing.assert_allclose(values[0], batch[name][i], rtol=rtol, atol=0)


def test_a_campaign_flown_in_time_reports_the_divergence_beside_the_frozen_events(tmp_path):
    """``solver.time_domain``: the summary's ``time_diverged`` is the column's share with
    its interval, outside the frozen events' union, and the report says it."""
    import yaml

    from tests.workflows.test_cli import lvstab

    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump({
        "vehicle": "default-controlled",
        "parameters": {"control/gain_scale": {"dist": "uniform", "low": 1.0, "high": 7.0}},
        "design": {"method": "lhs", "samples": 4, "seed": 1},
        "solver": {"margin_points": 3, "time_domain": True, "chunk": 4}}))
    out = tmp_path / "c"
    assert lvstab("campaign", "run", str(path), "--out", str(out), "--workers", "1",
                  "--no-progress").returncode == 0
    summary = json.loads(lvstab("campaign", "summary", str(out), "--json").stdout)
    events = summary["control"]["events"]
    from workflows.campaigns.directory import open_campaign

    table = open_campaign(out).results()
    assert events["time_diverged"]["failures"] == int(table["time_diverged"].sum())
    assert events["time_diverged"]["n"] == 4
    from workflows.reports.control_report import build_control

    (tmp_path / "r").mkdir()
    page = build_control(open_campaign(out), tmp_path / "r").read_text()
    p = events["time_diverged"]["p"]
    assert "P(the response diverges)" in page
    assert f'data-key="campaign.control.events.time_diverged.p" data-value="{p}"' in page


def test_the_open_loops_flutter_in_time_as_strict_json():
    """``--flutter --json`` in a fresh process (the strict parse of the document): the
    open-loop vehicle's elastic coordinates diverge after the frozen onset, its e-fold
    Mach after the onset."""
    from tests.workflows.test_cli import lvstab

    r = lvstab("simulate", "--vehicle", "default", "--mode", "1=1e-4", "--flutter", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["closed"] is False and out["divergence"]["diverged"] is True
    f = out["flutter"]
    assert f["onset"] < f["e_fold_mach"] and out["divergence"]["mach"] > f["onset"]
