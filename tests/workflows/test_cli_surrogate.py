"""The surrogate commands end to end on a small real campaign."""

import json

import pandas as pd
import pytest

from tests.workflows.test_cli import lvstab


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    out = tmp_path_factory.mktemp("s") / "c"
    run = lvstab("campaign", "run", "--out", str(out), "--samples", "64", "--no-progress")
    assert run.returncode == 0, run.stderr
    return out


@pytest.fixture(scope="module")
def model(campaign):
    out = lvstab("surrogate", "train", str(campaign), "--json")
    assert out.returncode == 0, out.stderr
    return campaign / "surrogate", json.loads(out.stdout)


def test_train_reports_metrics_and_baselines(model):
    _, metrics = model
    assert set(metrics) >= {"rmse", "mae", "r2", "max_error", "coverage95", "rmse_quadratic",
                            "rmse_gp"}
    assert metrics["rmse"] < 0.01 and metrics["r2"] > 0.99  # 64 runs only


def test_predict_from_and_to_files(model, tmp_path):
    path, _ = model
    frame = pd.DataFrame({"stiffness_scale": [1.0, 0.95], "normal_force_scale": [1.0, 1.1],
                          "nose_drag_scale": [1.0, 1.0], "friction_scale": [1.0, 1.0],
                          "chamber_pressure": [7e6, 7.2e6]})
    frame.to_csv(tmp_path / "in.csv", index=False)
    out = lvstab("surrogate", "predict", str(path), "--input", str(tmp_path / "in.csv"),
                 "--output", str(tmp_path / "out.parquet"))
    assert out.returncode == 0, out.stderr
    result = pd.read_parquet(tmp_path / "out.parquet")
    assert list(result.columns[-4:]) == ["onset_mean", "onset_std", "p_censored", "out_of_domain"]
    assert result["onset_mean"][0] == pytest.approx(1.0525, abs=0.01)  # the FE nominal onset
    assert result["onset_mean"][1] < result["onset_mean"][0]  # softer vehicle: earlier


@pytest.mark.parametrize(("args", "message"), [
    (("--set", "stiffness_scale=1.0"), "input: missing parameter 'normal_force_scale'"),
    (("--set", "stiffnes=1.0"), "--set: expected NAME=VALUE with NAME one of stiffness_scale"),
    (("--input", "x.txt"), "--input: expected a .csv or .parquet file"),
    ((), "give either --set NAME=VALUE ... or --input FILE"),
])
def test_predict_bad_input(model, args, message):
    path, _ = model
    out = lvstab("surrogate", "predict", str(path), *args)
    assert out.returncode == 2 and message in out.stderr.strip().splitlines()[0], out.stderr


def test_refine_adds_runs_and_reports_before_and_after(campaign, model):
    out = lvstab("surrogate", "refine", str(campaign), "--budget", "8", "--json")
    assert out.returncode == 0, out.stderr
    r = json.loads(out.stdout)
    assert r["added_runs"] == 8 and r["runs_total"] == 72
    assert set(r["before"]) == set(r["after"]) == {"p_surrogate", "p_failure_ci", "band"}
    assert (campaign / "refine" / "round-000" / "manifest.json").is_file()


def test_reliability_and_sobol(campaign, model):
    out = lvstab("surrogate", "reliability", str(campaign), "--samples", "100000", "--verify",
                 "16", "--json")
    assert out.returncode == 0, out.stderr
    r = json.loads(out.stdout)
    low, high = r["p_failure_ci"]
    assert 0 <= low <= r["p_failure"] <= high <= 1 and r["verified"] <= 16
    assert r["plain_monte_carlo"]["n"] == 64
    out = lvstab("surrogate", "sobol", str(campaign), "--samples", "1024", "--json")
    s = json.loads(out.stdout)
    assert max(s, key=lambda k: s[k]["ST"]) == "stiffness_scale"
