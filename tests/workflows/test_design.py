"""``lvstab design`` (workflows.studies.design, design_run): a known optimum found to the
optimiser's tolerance, NASA CR-826's case B made stable by a lead filter and checked
against python-control, a study resumed, and the refusals."""

import json
import os
from pathlib import Path

import control as ct
import numpy as np
import pytest
import yaml

from tests.workflows.test_cli import lvstab

ROOT = Path(__file__).parents[2]
pytestmark = pytest.mark.xdist_group("design")

Z, P = 2.0, 18.0  # the lead's zero (K_p / K_d) and the first-order actuator's pole, 1/s


def double_integrator(tmp_path: Path) -> Path:
    """A rigid body ``theta'' = -mu_c delta`` (no aerodynamics, no bending mode), the PD
    law ``K_p + K_d s`` with its zero at ``Z`` and the actuator ``P / (s + P)``: ``L =
    K (1 + s / Z) / (s^2 (1 + s / P))`` with ``K = gain_scale mu_c``."""
    book = {"kind": "databook", "units": "SI", "name": "double integrator",
            "flight_points": [{"time": 0.0, "mu_alpha": 0.0, "mu_c": 1.0, "thrust": 1.0e5,
                               "modes": []}],
            "control": {"attitude_sensor": "s", "rate_gyro": "s",
                        "gains": {"K_p": 1.0, "K_d": 1.0 / Z}, "gain_scale": 1.0,
                        "actuator": {"order": 1, "omega": P}}}
    path = tmp_path / "double.yaml"
    path.write_text(yaml.safe_dump(book))
    return path


def test_the_best_phase_margin_of_a_lead_on_a_double_integrator(tmp_path):
    """``L = K (1 + s/z) / (s^2 (1 + s/p))``: its phase ``-180 + atan(w/z) - atan(w/p)``
    is largest at ``w = sqrt(z p)``, ``asin((p - z)/(p + z))`` above -180 (53.13 deg for
    z = 2, p = 18), so the phase margin is best where the crossover is there: ``K* =
    z^(3/2) p^(1/2) = 12``. The study maximises the median of the worst normalised
    margin (here the phase margin over 30 deg: no gain crossover exists) over
    ``gain_scale`` in 1..100: 60 trials of TPE come within 0.5 degree of the optimum
    and never above it; the margin is that close for K in about 9.5..15 (its curvature
    there), so K within 30 % of K*."""
    book = double_integrator(tmp_path)
    study = tmp_path / "study.yaml"
    study.write_text(yaml.safe_dump({
        "vehicle": str(book),
        "parameters": {"flight_points/0/mu_c": {"dist": "normal", "mean": 1.0, "std": 1e-6}},
        "design": {"method": "lhs", "samples": 4, "seed": 1},
        "study": {"variables": {"control/gain_scale": {"low": 1.0, "high": 100.0,
                                                       "log": True}},
                  "objective": "quantile", "quantile": 0.5, "trials": 60, "seed": 3,
                  "confirm_samples": 4}}))
    out = lvstab("design", str(study), "--out", str(tmp_path / "out"), "--json")
    assert out.returncode == 0, out.stderr
    r = json.loads(out.stdout)
    best_pm = 30 * r["best"]["scoring"]["quantile"]
    optimum = np.degrees(np.arcsin((P - Z) / (P + Z)))
    assert optimum - 0.5 <= best_pm <= optimum + 1e-6
    k = r["variables"]["control/gain_scale"]["best"]
    assert abs(np.log(k / (Z**1.5 * P**0.5))) < np.log(1.3)


def first_order_loop(m, parts):
    """``L`` of one state of a plant with a first-order actuator as a python-control
    system built from the numbers alone (tests/fem/test_responses.py's plant): the
    readings weighted by the gains through the filter chain, the sign of ``1 + L = 0``."""
    from tests.fem.test_responses import first_order_plant

    plant, chain, Ky = first_order_plant(m, parts)
    return -(chain * ct.ss([], [], [], [[Ky[0], Ky[1]]]) * plant)


def test_case_b_is_made_stable_by_a_lead_found_by_the_study(tmp_path):
    """CR-826's case B (p. 67: "Obviously, Case B is unsatisfactory ... The simplest
    solution is to introduce some phase lead in the vicinity of 30-50 rad/sec") with a
    lead filter whose corners are the design variables, at the footnote's ``K_A = 1.8``
    (docs/examples/cr826-case-b-lead.yaml): the best design's closed loop is stable,
    its rigid margins meet 6 dB and 30 deg, and the phase margin it reports is
    python-control's on the same transfer function (frequency data on 20001 points:
    1e-4 degree); the start (no lead) is unstable."""
    from fem.flight.databook.plant import load_book
    from fem.flight.loop.margins import state_margins

    study = ROOT / "docs/examples/cr826-case-b-lead.yaml"
    out = tmp_path / "out"
    r = lvstab("design", str(study), "--out", str(out), "--json", "--trials", "40")
    assert r.returncode == 0, r.stderr
    result = json.loads(r.stdout)
    assert result["start"]["scoring"]["p_pass"] == 0
    assert result["best"]["fresh"]["p_pass"] == 1.0
    lead = result["best"]["params"]
    assert 10 < np.sqrt(lead["filters.lead.0.omega_zero"] * lead["filters.lead.0.omega_pole"]
                        ) < 120  # its most lead near the bending mode
    book = load_book(out / "design.yaml")
    m, parts = book.loop_parts(book.points)
    sm = state_margins(m, parts)
    assert sm.rigid_phase_margin_deg[0] >= 30 and sm.rigid_gain_margin_low_db[0] <= -6
    omega = np.geomspace(0.05, 600.0, 20_001)
    _, pm, _, _, wgc, _ = ct.stability_margins(ct.frd(first_order_loop(m, parts), omega,
                                                      smooth=True), returnall=True)
    pm, wgc = np.asarray(pm), np.asarray(wgc)
    rigid = np.abs(pm[wgc < 0.5 * sm.bending_frequency[0, 0]]).min()
    assert rigid == pytest.approx(sm.rigid_phase_margin_deg[0], abs=1e-4)
    # the report: every number on the page is the result's, its figures PNGs
    page = Path(result["report"])
    html = page.read_text()
    for key in ("best.fresh.p_pass", "start.fresh.p_pass", "overstated_by"):
        value = result
        for part in key.split("."):
            value = value[part]
        assert f'data-key="{key}" data-value="{json.dumps(value)}">{value:.4f}<' in html
    for name in ("history.png", "slices.png", "events.png"):
        assert (page.parent / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_study_is_resumed_not_restarted(tmp_path):
    """Run again with more trials, the study continues from its stored trials; another
    study file into the same directory is refused (results never mixed)."""
    study = tmp_path / "study.yaml"
    book = double_integrator(tmp_path)
    data = {"vehicle": str(book),
            "parameters": {"flight_points/0/mu_c": {"dist": "normal", "mean": 1.0,
                                                    "std": 0.05}},
            "design": {"method": "lhs", "samples": 8, "seed": 1},
            "study": {"variables": {"control/gain_scale": {"low": 1.0, "high": 50.0}},
                      "trials": 3, "confirm_samples": 8}}
    study.write_text(yaml.safe_dump(data))
    out = tmp_path / "out"
    first = lvstab("design", str(study), "--out", str(out), "--json")
    assert first.returncode == 0, first.stderr
    again = lvstab("design", str(study), "--out", str(out), "--json", "--trials", "5")
    assert "3 trials done, 2 to run" in again.stderr
    assert [h["trial"] for h in json.loads(again.stdout)["history"]] == [0, 1, 2, 3, 4]
    data["study"]["trials"] = 9
    other = tmp_path / "other.yaml"
    other.write_text(yaml.safe_dump(data))
    refused = lvstab("design", str(other), "--out", str(out))
    assert refused.returncode == 2 and "holds another study's trials" in refused.stderr


@pytest.mark.parametrize(("study", "message"), [
    ({"variables": {"control/gains/K_x": {"low": 0.1, "high": 1.0}}},
     r"study.variables.control/gains/K_x: not a number of the vehicle's control law"),
    ({"variables": {"control/actuator/omega": {"low": -5.0, "high": 10.0}}},
     r"leave the physical range"),
    ({"variables": {"control/rate_gyro": {"low": 5.0, "high": 50.0}}},
     r"leave the vehicle \(expected stations 0\.\.40 m"),
    ({"variables": {"tanks/none/damping": {"low": 0.01, "high": 0.1}}},
     r"study.variables.tanks/none/damping: .*no such"),
    ({"variables": {"control/gain_scale": {"low": 2.0, "high": 1.0}}}, r"low < high"),
    ({}, r"at least one design variable"),
    ({"variables": {"control/rate_gyro": {"choices": [12.0, 12.0]}}}, r"distinct values"),
    ({"variables": {"control/rate_gyro": {"choices": [12.0, 55.0]}}},
     r"leave the vehicle \(expected stations 0\.\.40 m"),
    ({"variables": {"control/gain_scale": {"low": 0.5, "high": 2.0}},
      "steps": {"at": [1.0]}}, r"study.steps: .*rise_time_max or overshoot_max"),
])
def test_bad_studies_are_refused_on_one_line_and_nothing_is_written(tmp_path, study, message):
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump({
        "vehicle": "default-controlled",
        "parameters": {"stiffness_scale": {"dist": "normal", "mean": 1.0, "std": 0.05}},
        "study": study}))
    out = tmp_path / "out"
    r = lvstab("design", str(path), "--out", str(out))
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert re_search(message, r.stderr) and not out.exists()


def test_a_study_without_an_uncertain_input_is_refused(tmp_path):
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump({"vehicle": "default-controlled", "study": {
        "variables": {"control/gain_scale": {"low": 0.5, "high": 2.0}}}}))
    r = lvstab("design", str(path), "--out", str(tmp_path / "out"))
    assert r.returncode == 2 and "at least one uncertain input is needed" in r.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(("study", "message"), [
    ({"require": ["rigid_phase", "bending_9"]},
     r"study.require: bending_9: the vehicle has no mode bending_9 \(its modes: bending_1"),
    ({"require": ["step_rise"]}, r"study.require: step_rise: not a requirement of this study"),
    ({"steps": {"at": [0.5, 3.5], "overshoot_max": 0.2}},
     r"at: Mach 3.5 is past the burnout"),
])
def test_requirements_the_plant_does_not_have_are_refused_before_anything_is_written(
        tmp_path, study, message):
    """What only the frozen plant can tell (the modes it has, where the samples burn
    out) is checked before the study's directory is made: one line, exit 2."""
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump({
        "vehicle": "default-controlled",
        "parameters": {"stiffness_scale": {"dist": "normal", "mean": 1.0, "std": 0.05}},
        "design": {"method": "lhs", "samples": 3, "seed": 1}, "solver": {"margin_points": 3},
        "study": {"variables": {"control/gain_scale": {"low": 0.5, "high": 2.0}}, **study}}))
    out = tmp_path / "out"
    r = lvstab("design", str(path), "--out", str(out))
    last = r.stderr.strip().splitlines()[-1]  # after the progress line of the freezing
    assert r.returncode == 2 and r.stderr.count("error") == 1, r.stderr
    assert last.startswith("lvstab: error: ") and re_search(message, last)
    assert not out.exists()


def test_step_requirements_a_station_choice_and_the_nominal_constraint(tmp_path):
    """A study with the attitude command's step requirements at two named states, the
    rate gyro's station as a choice of three, only some requirements counted and the
    nominal vehicle's margins as a constraint: the start's step events are each
    sample's own step responses computed state by state on its own vehicle (one
    sample, one state at a time: no batch's ordering to share); the best station is
    one of the choices; the nominal score is the nominal vehicle file's own (its full
    route, no samples), and the best is feasible exactly where it passes."""
    from fem.flight.ascent.parameters import Parameters
    from fem.flight.definition.vehicle import load_vehicle
    from fem.flight.studies.loop_design import FrozenPlant, full_margins
    from workflows.campaigns.evaluate import chunk_parameters
    from workflows.campaigns.lifecycle import draw_samples
    from workflows.studies.design import load_study, score
    from workflows.studies.design_run import run_study

    require = ["rigid_gain_low", "rigid_phase", "bending_1", "step_rise", "step_overshoot"]
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump({
        "vehicle": "default-controlled",
        "parameters": {"stiffness_scale": {"dist": "normal", "mean": 1.0, "std": 0.05},
                       "normal_force_scale": {"dist": "normal", "mean": 1.0, "std": 0.1}},
        "design": {"method": "lhs", "samples": 6, "seed": 5}, "solver": {"margin_points": 4},
        "study": {"variables": {"control/design/factor": {"low": 0.8, "high": 2.0},
                                "control/rate_gyro": {"choices": [10.0, 14.0, 18.0]}},
                  "steps": {"at": [0.6, 1.6], "rise_time_max": 0.6, "overshoot_max": 0.3},
                  "require": require, "nominal_margins": True, "trials": 5,
                  "confirm_samples": 8}}))
    study = load_study(path)
    r = run_study(study, tmp_path / "out", progress=False)
    assert r["requirements"] == require
    assert r["variables"]["control/rate_gyro"]["best"] in (10.0, 14.0, 18.0)
    vehicle = load_vehicle("default-controlled")
    settings, _ = study.config.task_settings()
    params, _ = chunk_parameters(vehicle, settings, draw_samples(study.config))
    t = np.arange(0, 5.0 + 1e-9, 0.01)
    rise, over = np.zeros(6, bool), np.zeros(6, bool)
    for i in range(6):
        for mach in (0.6, 1.6):
            one = FrozenPlant.of_vehicle(vehicle, params.take([i]), at=np.array([mach]))
            steps = one.steps(t)
            rise[i] |= steps["rise_time"][0] > 0.6
            over[i] |= steps["overshoot"][0] > 0.3
    events = r["start"]["scoring"]["events"]
    assert events["step_rise"] == pytest.approx(rise.mean(), abs=1e-12)
    assert events["step_overshoot"] == pytest.approx(over.mean(), abs=1e-12)
    assert 0 < over.mean() < 1 or 0 < rise.mean() < 1  # the requirement does divide them
    designed = load_vehicle(tmp_path / "out" / "design.yaml")
    full = full_margins(designed, Parameters(), {}, points=4)
    assert r["best"]["nominal"]["quantile"] == pytest.approx(
        score(full, study.block.model_copy(update={"require": None}))["quantile"], rel=1e-9)
    assert r["nominal_margins"]["feasible"] == r["best"]["nominal"]["passes"]
    steps = r["steps"]
    assert steps["at"] == [0.6, 1.6] and len(steps["best"]["y"]) == 2


def test_trials_on_a_dask_cluster_share_one_storage(tmp_path):
    """``--dask``: two local workers each freeze the plants and draw trials from the
    study's sqlite storage until it holds the total (at most one more per other worker:
    trials that finish at once); every trial ran on a worker, none here; the result
    is read from the storage as a local study's is."""
    import optuna

    from workflows.campaigns.cluster import dask_client
    from workflows.studies.design import load_study
    from workflows.studies.design_run import run_study

    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump({
        "vehicle": "default-controlled",
        "parameters": {"stiffness_scale": {"dist": "normal", "mean": 1.0, "std": 0.05}},
        "design": {"method": "lhs", "samples": 4, "seed": 3}, "solver": {"margin_points": 3},
        "study": {"variables": {"control/design/factor": {"low": 0.8, "high": 2.0}},
                  "trials": 6, "confirm_samples": 4}}))
    study = load_study(path)
    with dask_client(workers=2) as client:
        r = run_study(study, tmp_path / "out", progress=False, client=client)
    assert 6 <= r["trials"] <= 7
    trials = optuna.load_study(study_name="design",
                               storage=f"sqlite:///{tmp_path / 'out' / 'study.db'}").trials
    ran = {t.user_attrs["process"] for t in trials}
    assert os.getpid() not in ran and len(ran) >= 1
    assert r["best"]["scoring"]["p_pass"] == max(t.user_attrs["p_pass"] for t in trials)


def re_search(pattern: str, text: str) -> bool:
    import re

    return re.search(pattern, text) is not None


def test_a_plant_variable_freezes_the_plant_of_the_vehicle_with_it(tmp_path):
    """A variable of the plant (a tank's baffle damping, a sensor's station) is written
    into the vehicle file and the samples' plant frozen anew for it: its margins are
    the full route's of that vehicle file on the same samples (to round-off)."""
    from fem.flight.ascent.variants import with_values
    from fem.flight.studies.loop_design import full_margins
    from tests.fem.test_loop_design import difference
    from workflows.campaigns.evaluate import chunk_parameters
    from workflows.campaigns.lifecycle import draw_samples
    from workflows.studies.design import load_study
    from workflows.studies.design_plants import Plants, freeze

    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump({
        "vehicle": "default-liquid",
        "parameters": {"stiffness_scale": {"dist": "normal", "mean": 1.0, "std": 0.05}},
        "design": {"method": "lhs", "samples": 3, "seed": 4}, "mach": {"max": 1.9},
        "study": {"variables": {"tanks/stage 2 tank/damping": {"low": 0.005, "high": 0.1},
                                "control/rate_gyro": {"low": 10.0, "high": 18.0}},
                  "points": 4}}))
    study = load_study(path)
    vehicle, first = freeze(study)
    plant = first.margins
    values = {"tanks/stage 2 tank/damping": 0.06, "control/rate_gyro": 12.5}
    cheap = Plants(study, first)(values).margins.margins({"control/design/factor": 1.4})
    settings, _ = study.config.task_settings()
    params, _ = chunk_parameters(vehicle, settings, draw_samples(study.config))
    full = full_margins(with_values(vehicle, values), params, {"control/design/factor": 1.4},
                        mach_max=1.9, points=4)
    assert difference(cheap, full) < 1e-9
    nominal = plant.margins({"control/design/factor": 1.4})  # the values do matter
    assert np.abs(cheap.shaped("slosh_peak_db") - nominal.shaped("slosh_peak_db")).max() > 0.1


def test_a_segment_vehicles_study_writes_a_vehicle_every_command_loads(tmp_path):
    """``default-controlled`` with its schedule's design numbers and an added low-pass
    as the design: the study runs on its samples, the designed vehicle file is read
    by ``lvstab margins`` and holds the best values and the filter the result names,
    and the report draws both designs' margins along the trajectory."""
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump({
        "vehicle": "default-controlled",
        "parameters": {"stiffness_scale": {"dist": "normal", "mean": 1.0, "std": 0.05}},
        "design": {"method": "lhs", "samples": 6, "seed": 4},
        "study": {"variables": {"control/design/factor": {"low": 0.9, "high": 1.8}},
                  "filters": {"none": [], "lowpass": [{"type": "lowpass", "zeta": 0.7,
                                                       "omega": {"low": 150.0,
                                                                 "high": 400.0}}]},
                  "trials": 4, "points": 5, "confirm_samples": 6}}))
    out = tmp_path / "out"
    r = lvstab("design", str(path), "--out", str(out), "--json")
    assert r.returncode == 0, r.stderr
    result = json.loads(r.stdout)
    margins = lvstab("margins", "--vehicle", str(out / "design.yaml"), "--points", "5",
                     "--json")
    assert margins.returncode == 0, margins.stderr
    designed = yaml.safe_load((out / "design.yaml").read_text())["control"]
    assert designed["design"]["factor"] == pytest.approx(
        result["variables"]["control/design/factor"]["best"])
    added = [f for f in designed["filters"] if f["type"] == "lowpass"]
    assert len(added) == (result["filters"] == "lowpass")
    for name in ("margins-start.png", "margins-best.png"):
        assert (out / "report" / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_starting_design_scores_the_campaigns_answer(tmp_path):
    """The study's start on its scoring samples is the campaign's answer on the same
    samples (the campaign file the study is made of, its margins at the same flight
    states): every requirement event's share the same, with samples that vary a law
    number (the actuator) and a station (the gyro)."""
    from workflows.campaigns.lifecycle import run, summary
    from workflows.studies.design import load_study, score
    from workflows.studies.design_plants import freeze

    campaign = {"vehicle": "default-controlled",
                "parameters": {"stiffness_scale": {"dist": "normal", "mean": 1.0, "std": 0.05},
                               "control/rate_gyro": {"dist": "normal", "mean": 14.0,
                                                     "std": 1.0},
                               "control/actuator/omega": {"dist": "normal", "mean": 50.0,
                                                          "std": 5.0}},
                "design": {"method": "lhs", "samples": 24, "seed": 2026},
                "solver": {"margin_points": 8}}
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump({**campaign, "study": {
        "variables": {"control/design/factor": {"low": 0.8, "high": 2.0}}}}))
    study = load_study(path)
    assert study.points == 8  # the campaign's margin states
    plant = freeze(study)[1].margins
    ours = score(plant.margins({}), study.block)
    run(study.config, tmp_path / "c", workers=1, progress=False)
    events = summary(tmp_path / "c").control["events"]
    for name, share in ours["events"].items():
        if name in events:
            assert share == pytest.approx(events[name]["p"], abs=1e-12), name
    assert 1 - ours["p_pass"] == pytest.approx(events["any"]["p"], abs=1e-12)
