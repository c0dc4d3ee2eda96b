"""The vehicle commands end to end, through a subprocess."""

import json
import struct

import pytest

from tests.workflows.test_cli import lvstab


def is_png(path) -> bool:
    data = path.read_bytes()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        return False
    width, height = struct.unpack(">II", data[16:24])
    return width > 100 and height > 100


def test_vehicle_show_json():
    out = lvstab("vehicle", "show", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    # the spec's "about 21.5 t" and "about 72 rad/s" to their last digit; the thrust the
    # throat is sized for, exactly
    assert data["mass"] == pytest.approx(21.5e3, rel=1e-3)
    assert data["thrust"] == pytest.approx(5.14e6, rel=1e-9)
    assert 19 < data["center_of_mass"] < 22
    assert data["first_elastic_frequency"] == pytest.approx(72, rel=0.02)
    assert data["assumptions"]


def test_set_changes_what_it_names():
    out = lvstab("vehicle", "show", "--json", "--set", "stiffness_scale=1.21",
                 "--set", "chamber_pressure=7.7e6")
    data = json.loads(out.stdout)
    nominal = json.loads(lvstab("vehicle", "show", "--json").stdout)
    # frequencies scale with sqrt(EI); thrust nearly with p_c (the p_a A_e term is fixed)
    assert data["first_elastic_frequency"] == pytest.approx(
        1.1 * nominal["first_elastic_frequency"], rel=1e-9)
    assert 1.09 < data["thrust"] / nominal["thrust"] < 1.11
    assert data["mass"] == nominal["mass"]


def test_sweep_json_and_plot(tmp_path):
    plot = tmp_path / "sweep.png"
    out = lvstab("sweep", "--json", "--points", "40", "--plot", str(plot))
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    onset = data["onset"]
    assert set(onset) >= {"mach", "type", "branch", "frequency", "censored"}
    assert 0.8 < onset["mach"] < 1.5 and onset["type"] == "flutter" and onset["branch"] == 1
    assert data["rigid_onset"]["mach"] == pytest.approx(0.05)
    first = next(b for b in data["branches"] if b["branch"] == 1)
    # the tracked interval starts within one sweep step of the bisected onset
    step = (2.8 - 0.05) / 39
    assert abs(first["intervals"][0]["start"] - onset["mach"]) <= step
    assert is_png(plot)


def test_pc_profile_moves_the_onset():
    base = json.loads(lvstab("sweep", "--json", "--points", "20").stdout)["onset"]["mach"]
    more = json.loads(lvstab("sweep", "--json", "--points", "20", "--pc-profile",
                             "0:1,0.5:1.5,3:1.5").stdout)["onset"]["mach"]
    assert more != pytest.approx(base, abs=1e-3)  # moves by more than the bisection tolerance


def test_thrust_sweep_velocity_terms_lower_the_critical_thrust(tmp_path):
    """The paper's section 5.2 finding, at c = 500 m/s."""
    plot = tmp_path / "thrust.png"
    out = lvstab("thrust-sweep", "--speed", "500", "--json", "--plot", str(plot), "--points", "41")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    with_v = data["with_velocity_terms"]["critical_q_over_pi2"]
    without = data["without_velocity_terms"]["critical_q_over_pi2"]
    assert with_v is not None and without is not None and with_v < without
    assert is_png(plot)


def test_terms_table():
    out = lvstab("terms", "--mach", "2.5", "--json")
    assert out.returncode == 0, out.stderr
    rows = {r["term"]: r for r in json.loads(out.stdout)["terms"]}
    assert set(rows) >= {"K_E", "K_I", "K_A", "K_w", "K_a1", "K_a2", "C_1", "C_2", "K_AR",
                         "C_AR", "K_nc1"}
    # the paper's ordering: K_E >> |K_I| > |K_A| >> the rest; no lift on the cylinder
    assert rows["K_E"]["value"] > 100 * abs(rows["K_I"]["value"])
    assert abs(rows["K_I"]["value"]) > abs(rows["K_A"]["value"]) > abs(rows["K_w"]["value"])
    assert rows["K_AR"]["value"] == 0 and rows["C_AR"]["value"] == 0


@pytest.mark.parametrize(("args", "message"), [
    (("sweep", "--set", "stiffness=1"), "--set: expected NAME=VALUE with NAME one of"),
    (("sweep", "--mach", "2:1"), "--mach: expected A:B with numbers A < B"),
    (("sweep", "--pc-profile", "0:1,x"), "--pc-profile: expected MACH:RATIO pairs"),
    (("vehicle", "show", "--vehicle", "missing.yaml"), "missing.yaml: no such file"),
    (("terms", "--mach=-1"), "--mach: expected a Mach number >= 0"),
    (("sweep", "--model", "newton"), "--model: expected one of paper, consistent-loads, "
                                     "body-frame, got 'newton'"),
    (("model-form", "--mach", "0:x"), "--mach: expected A:B with numbers A < B"),
    (("thrust-sweep", "--speed", "-1"), "--speed: expected a speed >= 0"),
])
def test_bad_vehicle_input(args, message):
    out = lvstab(*args)
    assert out.returncode == 2 and out.stdout == ""
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], out.stderr


def test_terms_past_burnout_hold_the_state_and_say_so():
    """The paper's Table 3 is at Mach 3.0, past the default vehicle's burnout at 2.90."""
    data = json.loads(lvstab("terms", "--mach", "3.0", "--json").stdout)
    assert "past burnout" in data["held"] and "held at burnout" in data["held"]
    text = lvstab("terms", "--mach", "3.0").stdout
    assert "note: Mach 3 is past burnout" in text
    assert json.loads(lvstab("terms", "--mach", "2.5", "--json").stdout)["held"] is None


def test_model_form_table():
    """One row per preset; the review's numbers (docs/model.md): onset 1.05 under the
    paper's form, about 1.25 with consistent loads, none in the body frame."""
    out = lvstab("model-form", "--json")
    assert out.returncode == 0, out.stderr
    rows = {r["model"]: r for r in json.loads(out.stdout)["presets"]}
    assert list(rows) == ["paper", "consistent-loads", "body-frame"]
    assert set(rows["paper"]["onset"]) == {"mach", "type", "branch", "frequency", "censored",
                                           "at_start"}
    # the review's numbers as stated (1.0525 to 4 digits, "about 1.25", "+-4.6i")
    assert rows["paper"]["onset"]["mach"] == pytest.approx(1.0525, abs=5e-4)
    assert rows["consistent-loads"]["onset"]["mach"] == pytest.approx(1.25, abs=0.01)
    assert rows["body-frame"]["onset"]["censored"] and rows["body-frame"]["onset"]["type"] is None
    assert abs(rows["paper"]["rigid_pitch_at_rest"][1]) == pytest.approx(4.6, rel=0.01)
    assert rows["body-frame"]["switches"] == {"thrust_split": "consistent",
                                              "velocity_terms": "off",
                                              "mass_rate_damping": "off"}
    table = lvstab("model-form").stdout
    assert "consistent-loads" in table and "none up to Mach 2.8000 (censored)" in table


def test_sweep_flags_an_onset_at_the_start():
    data = json.loads(lvstab("sweep", "--json", "--points", "20", "--mach", "1.2:2.8").stdout)
    assert data["onset"]["at_start"] is True and data["onset"]["mach"] == 1.2
    assert data["onset"]["branch"] == 1 and not data["onset"]["censored"]
    first = next(b for b in data["branches"] if b["branch"] == 1)
    assert first["intervals"][0]["start"] == 1.2  # what the table lists, the onset says


def test_model_option_changes_the_analysis():
    nominal = json.loads(lvstab("sweep", "--json", "--points", "20").stdout)["onset"]
    body = json.loads(lvstab("sweep", "--json", "--points", "20", "--model", "body-frame")
                      .stdout)["onset"]
    assert not nominal["censored"] and body["censored"]


def test_bad_vehicle_file_through_the_cli(tmp_path):
    from importlib import resources

    text = resources.files("fem.flight.definition").joinpath(
        "data/default_vehicle.yaml").read_text()
    path = tmp_path / "v.yaml"
    path.write_text(text.replace("burning_segments: [stage 1]", "burning_segments: [stage 3]"))
    out = lvstab("vehicle", "show", "--vehicle", str(path))
    assert out.returncode == 2 and out.stdout == ""
    assert out.stderr.strip().startswith(
        f"lvstab: error: {path}: motor.burning_segments: no segment named 'stage 3'")


def test_burnout_agrees_in_the_library_the_sweep_and_the_campaign_task():
    """One sample's burnout Mach three ways: the trajectory without a Mach limit
    (library), ``lvstab sweep --json`` (a range past burnout), and the campaign task's
    ``end_mach`` with a sweep range past burnout (where the sweep ends): the same to the
    trajectory's tolerance (1e-8; each integrates to its own range)."""
    import pandas as pd

    from fem.flight.ascent.trajectory import Trajectories
    from fem.flight.definition.spec import default_vehicle_spec
    from fem.flight.definition.vehicle import default_vehicle
    from workflows.campaigns.config import default_campaign
    from workflows.campaigns.evaluate import evaluate_chunk

    x = {"nose_drag_scale": 1.1, "friction_scale": 0.9, "chamber_pressure": 7.3e6}
    library = Trajectories(default_vehicle(), **x).burnout_mach[0]
    out = lvstab("sweep", "--json", "--points", "11", "--mach", "0.05:3.2",
                 *[a for k, v in x.items() for a in ("--set", f"{k}={v}")])
    assert out.returncode == 0, out.stderr
    settings, mach = default_campaign().task_settings()
    task = evaluate_chunk(default_vehicle_spec().model_dump(mode="json"), settings,
                          {**mach, "max": 3.2},
                          pd.DataFrame({"sample": [0], **{k: [v] for k, v in x.items()}}))
    assert 2.8 < library < 3.2
    assert json.loads(out.stdout)["burnout_mach"] == pytest.approx(library, rel=1e-8)
    assert task["end_mach"][0] == pytest.approx(library, rel=1e-8)
