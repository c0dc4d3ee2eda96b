"""The surrogate commands end to end on a small real campaign."""

import json
from pathlib import Path

import pandas as pd
import pytest

from tests.workflows.test_cli import lvstab

# Its module-scoped fixtures are built once: every test of the module on one xdist worker.
pytestmark = pytest.mark.xdist_group("cli-surrogate")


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
    # the seconds each part took, the model files free of them (the same campaign and
    # seed give the same files)
    assert metrics["train_seconds"] > 0 and metrics["baseline_seconds"] > 0
    meta = json.loads((Path(metrics["model"]) / "metadata.json").read_text())
    assert "train_seconds" not in meta["metrics"] and meta["settings"]["precision"] == "float32"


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
    (("--set", "stiffnes=1.0"), "--set: expected NAME=VALUE with NAME one of stiffness_scale"),
    (("--input", "x.txt"), "--input: expected a .csv or .parquet file"),
    ((), "give either --set NAME=VALUE ... or --input FILE"),
])
def test_predict_bad_input(model, args, message):
    path, _ = model
    out = lvstab("surrogate", "predict", str(path), *args)
    assert out.returncode == 2 and message in out.stderr.strip().splitlines()[0], out.stderr


def test_predict_fills_left_out_parameters_with_nominal_values(model):
    """Issue 12: a query naming only some parameters takes the training campaign's means
    for the others, and says which."""
    path, _ = model
    out = lvstab("surrogate", "predict", str(path), "--set", "stiffness_scale=0.95", "--json")
    assert out.returncode == 0, out.stderr
    assert "nominal (mean) values for normal_force_scale, nose_drag_scale, friction_scale, " \
           "chamber_pressure" in out.stderr
    row = json.loads(out.stdout)[0]
    assert row["filled"] == ["normal_force_scale", "nose_drag_scale", "friction_scale",
                             "chamber_pressure"]
    full = lvstab("surrogate", "predict", str(path), "--set", "stiffness_scale=0.95",
                  "--set", "normal_force_scale=1", "--set", "nose_drag_scale=1",
                  "--set", "friction_scale=1", "--set", "chamber_pressure=7e6", "--json")
    assert json.loads(full.stdout)[0]["onset_mean"] == row["onset_mean"]
    text = lvstab("surrogate", "predict", str(path), "--set", "stiffness_scale=0.95").stdout
    assert text.split()[:4] == ["onset_mean", "onset_std", "p_censored", "out_of_domain"]


@pytest.mark.slow  # half a minute; refinement rounds are read back in test_surrogate_jobs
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


@pytest.mark.slow  # its minute in `make test-slow`: the suite stays within 10 minutes
def test_rare_event_reliability_of_a_campaign_directory_uses_its_surrogate(campaign, model):
    """``lvstab reliability DIR``: the trained surrogate starts FORM and decides the
    importance samples it is sure of; the FE model verifies the rest. Without it
    (``--no-surrogate``) the same estimate costs FE onsets only."""
    out = lvstab("reliability", str(campaign), "--method", "is", "--json")
    assert out.returncode == 0, out.stderr
    r = json.loads(out.stdout)
    assert r["n_surrogate"] > 0 and 0 < r["n_fe"] < r["details"]["samples"]
    plain = lvstab("reliability", str(campaign), "--method", "form", "--no-surrogate",
                   "--json")
    p = json.loads(plain.stdout)
    assert p["n_surrogate"] == 0 and p["m_req"] == r["m_req"] == 0.9
    # the same design point, found from two starts, to the search's tolerance
    for name, value in p["design_point"].items():
        assert r["design_point"][name] == pytest.approx(value, rel=1e-2), name


def test_campaign_status_and_summary_of_a_complete_campaign(campaign):
    """status and summary on the success path, the summary checked against the stored
    results with the test's own arithmetic (Clopper-Pearson from scipy's binomtest)."""
    from scipy import stats

    out = lvstab("campaign", "status", str(campaign), "--json")
    assert out.returncode == 0, out.stderr
    st = json.loads(out.stdout)
    assert st["status"] == "complete" and st["samples"] == st["computed"] == 64
    assert st["chunks"] == 4 and st["chunks_missing"] == 0
    parts = sorted((campaign / "results").glob("part-*.parquet"))
    results = pd.concat(pd.read_parquet(p) for p in parts)
    ok = results[results["status"] == "ok"]
    k = int(((ok["onset_mach"] < 0.9) & ~ok["censored"]).sum())
    ci = stats.binomtest(k, 64).proportion_ci(confidence_level=0.95, method="exact")
    text = lvstab("campaign", "summary", str(campaign)).stdout
    assert f"P(onset < 0.9)     {k / 64:.4f}  (95 % Clopper-Pearson {ci.low:.4f} .. " \
           f"{ci.high:.4f}; {k} of 64)" in text
    assert f"onset q50          {ok['onset_mach'].quantile(0.5):.4f}" in text


@pytest.mark.slow  # its minute in `make test-slow`: the suite stays within 10 minutes
def test_train_with_a_separate_test_campaign(campaign, tmp_path):
    other = tmp_path / "other"
    run = lvstab("campaign", "run", "--out", str(other), "--samples", "16", "--seed", "99",
                 "--no-progress")
    assert run.returncode == 0, run.stderr
    out = lvstab("surrogate", "train", str(campaign), "--out", str(tmp_path / "m"), "--test",
                 str(other))
    assert out.returncode == 0, out.stderr
    t = json.loads((tmp_path / "m" / "metadata.json").read_text())["metrics"]["separate_test"]
    assert t["n"] == 16 and t["rmse"] < 0.01  # 64 training runs; onsets spread ~0.05
    assert (f"separate campaign (16 runs): RMSE {t['rmse']:.6g}, R^2 {t['r2']:.6g}, "
            f"coverage {t['coverage95']:.3f}") in out.stdout


@pytest.mark.slow  # the report itself is built in test_report and by the demo
def test_report_command(campaign, model):
    """The command's options reach the report (the rare events left out here: they are
    the library report's and the demo's, tests/workflows/test_campaign_report.py)."""
    stale = campaign / "report" / "importance.png"  # as an earlier report leaves it
    stale.parent.mkdir(exist_ok=True)
    stale.write_bytes(b"\x89PNG")
    out = lvstab("report", str(campaign), "--samples", "20000", "--verify", "8",
                 "--no-rare-events")
    assert out.returncode == 0, out.stderr
    page = campaign / "report" / "index.html"
    assert out.stdout.strip() == f"report: {page}"
    summary = json.loads((page.parent / "summary.json").read_text())
    assert summary["campaign"]["n"] == 64 and summary["reliability"]["n"] == 20000
    assert summary["reliability"]["verified"] <= 8 and not summary["rare_events"]["computed"]
    assert not stale.exists()  # no figure of another report beside this one
    assert "<h2>Model form</h2>" in page.read_text()
