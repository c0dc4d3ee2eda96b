"""The liquid vehicle end to end: the built-in ``default-liquid``'s summary, margins and
locus with its slosh mode, a campaign over its fill and baffle damping recording the
slosh margin and its event, and bad tanks and point masses refused by the command line
(one line, exit 2, nothing written)."""

from pathlib import Path

import pytest
import yaml

from fem.flight.definition.spec import default_vehicle_spec
from tests.workflows.refusals import assert_refused
from tests.workflows.test_cli_control import refused, run
from workflows.campaigns.directory import open_campaign

pytestmark = pytest.mark.xdist_group("control-cli")


def test_the_liquid_vehicle_lists_its_tank_and_slosh_margin():
    summary = run("vehicle", "show", "--vehicle", "default-liquid")
    (tank,) = summary["tanks"]
    assert tank["name"] == "stage 2 tank" and tank["liquid"] == pytest.approx(2198.6, abs=0.1)
    margins = run("margins", "--vehicle", "default-liquid", "--points", "6",
                  "--mach", "0.05:1.9")
    slosh = margins["minimum"]["slosh_1"]
    assert slosh["kind"] == "gain" and slosh["value"] >= 6.0  # the design meets it here
    assert margins["requirements"]["slosh_gain_db"] == 6.0
    assert len(margins["slosh"]) == 1 and len(margins["slosh"][0]["margin"]) == 6


def test_the_locus_names_the_slosh_branch():
    out = run("locus", "--vehicle", "default-liquid", "--at", "1.5", "--gain", "0.3:8",
              "--points", "20")
    labels = {b["label"] for b in out["branches"]}
    assert "slosh 1" in labels and "bending 1" in labels and "rigid" in labels
    slosh = [b for b in out["branches"] if b["label"] == "slosh 1"]
    assert all(p[0] < 0 for b in slosh for p in b["poles"])  # gain stabilised: stays left


def test_a_campaign_over_fill_and_damping_records_the_slosh_margin(tmp_path: Path):
    from workflows.cli import main

    config = tmp_path / "liquid.yaml"
    config.write_text(yaml.safe_dump({
        "vehicle": "default-liquid", "mach": {"min": 0.05, "max": 1.9},
        "parameters": {"tanks/stage 2 tank/fill": {"dist": "uniform", "low": 0.6, "high": 0.98},
                       "tanks/stage 2 tank/damping": {"dist": "lognormal", "mean": 0.02,
                                                      "std": 0.01}},
        "design": {"method": "lhs", "samples": 6, "seed": 7},
        "solver": {"margin_points": 6}}))
    assert main(["campaign", "run", str(config), "--out", str(tmp_path / "run"),
                 "--workers", "1"]) == 0
    frame = open_campaign(tmp_path / "run").results()
    assert {"tanks/stage 2 tank/fill", "slosh_1_margin_ratio"} <= set(frame.columns)
    assert frame["slosh_1_margin_ratio"].notna().all()
    summary = run("campaign", "summary", str(tmp_path / "run"))
    assert "slosh_1" in summary["control"]["events"]


TANK = {"name": "t", "segment": "stage 2", "radius": 1.0, "density": 800.0, "fill": 0.2,
        "length": 4.0, "bottom": 22.0}


@pytest.mark.parametrize(("change", "message"), [
    ({"tanks": [{**TANK, "fill": 1.5}]}, "tanks.0.fill"),
    ({"tanks": [{**TANK, "radius": 2.0}]}, "tanks.t.radius: expected at most the segment's"),
    ({"tanks": [{**TANK, "damping": -0.1}]}, "tanks.0.damping"),
    ({"masses": [{"name": "m", "station": 3.3, "mass": 100.0}]},
     "masses.m.station: expected a node of the mesh"),
    ({"masses": [{"name": "m", "station": 3.2, "mass": 100.0, "offset": 0.2}]},
     "offset: a point mass off the axis is not modelled"),
])
def test_bad_tanks_and_masses_are_refused(tmp_path: Path, capsys, change, message):
    vehicle = tmp_path / "vehicle.yaml"
    vehicle.write_text(yaml.safe_dump({**default_vehicle_spec().model_dump(mode="json"),
                                       **change}))
    assert message in refused(capsys, "vehicle", "show", "--vehicle", str(vehicle))
    assert_refused(tmp_path, {"vehicle": str(vehicle),
                              "parameters": {"stiffness_scale": {"dist": "normal", "mean": 1.0,
                                                                 "std": 0.05}},
                              "design": {"method": "lhs", "samples": 4, "seed": 1}}, message)
