"""The benchmarks' targets, as slow tests (make test-slow): each runs the benchmark
script once and checks its JSON against the issue's targets."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).parents[1]


def bench(name: str, *args: str) -> dict:
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / name), "--json", *args],
                         capture_output=True, text=True, cwd=ROOT, timeout=3600)
    assert out.returncode == 0, out.stderr[-2000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.slow
def test_surrogate_targets(tmp_path):
    r = bench("surrogate.py", "--work", str(tmp_path))
    assert r["rmse"] <= 0.002 and r["r2"] >= 0.999
    assert r["wide_rmse"] <= 0.01
    assert set(r["campaigns"]) == {"default", "wide", "field"}
    for name, c in r["campaigns"].items():  # the ensemble earns its place on each
        assert c["rmse"] <= c["rmse_gp"] and c["rmse"] <= c["rmse_quadratic"], name
        assert 0.90 <= c["coverage95"] <= 0.98, name
    assert r["campaigns"]["field"]["n_inputs"] >= 5 + 8 + 2


@pytest.mark.slow
def test_onset_kernel_targets():
    r = bench("onset.py")
    assert r["speedup"] >= 100 and r["max_onset_difference"] <= 0.003 and r["types_agree"]


@pytest.mark.slow
def test_assembly_targets():
    r = bench("assembly.py")
    assert r["assembly_speedup"] >= 50 and r["assembly_overhead"] <= 0.20
    assert r["reduced_speedup"] >= 20 and r["reduced_max_rel_error"] <= 1e-4


@pytest.mark.slow
def test_calibration_targets():
    r = bench("calibration.py")
    assert min(r["eigen_solutions_per_s"].values()) >= 500
    c = r["calibration"]
    assert c["converged"] and c["min_ess"] >= 400 and c["max_rhat"] < 1.05


@pytest.mark.slow
def test_reliability_targets():
    r = bench("reliability.py")
    assert r["form_fe_calls"] <= 50 and r["gradient_cost_ratio"] <= 1.5
    assert min(r["is_cov"], r["subset_cov"]) <= 0.10 and r["fe_calls"] <= 2000
    assert r["is_inside_reference"]
    assert 0.5 <= r["form_ratio"] <= 2 and 0.5 <= r["sorm_ratio"] <= 2
    assert r["auto_inside_reference"]
    small, large = r["auto_budgets"]  # five times the budget buys a narrower interval
    assert large["inside_reference"] and large["width"] <= 0.6 * small["width"]
    rows = r["test_functions"]
    assert len(rows) >= 8 and all(row["covered"] for row in rows)
    assert all(abs(np.log(row["ratio"])) <= np.log(1.3) for row in rows)
    assert all(c["calls"] <= 150 for c in r["form_test_function_calls"].values())
    two = r["two_region"]  # the FE case with two failure regions: auto finds both
    ref, auto = two["reference"], two["auto"]
    gyro, omega = (two["names"].index(n) for n in ("control/rate_gyro",
                                                    "control/actuator/omega"))
    found = [p["u"] for p in auto["design_points"]]
    assert any(u[gyro] > 2.5 for u in found) and any(u[omega] < -2.5 for u in found)
    assert auto["ci"][0] <= ref["ci"][1] and ref["ci"][0] <= auto["ci"][1]
    assert abs(np.log(auto["ratio"])) <= np.log(1.3)
    # the reference's own check: the share of its outright decisions the FE model
    # overturns, times the probability of those decisions, moves it by under a tenth
    moved = ((1 - ref["below_failed"] / ref["below_checked"]) * ref["p_below"]
             + ref["near_safe_failed"] / ref["near_safe_checked"] * ref["p_near_safe"])
    assert moved <= 0.1 * ref["p"]


@pytest.mark.slow  # each imports the whole stack in a process of its own: half a minute
@pytest.mark.parametrize("name", sorted(p.name for p in (ROOT / "benchmarks").glob("*.py")))
def test_every_benchmark_script_starts(name):
    """Not slow: each script imports what it needs when run as `python benchmarks/X.py`
    (the loop oracle moved to tests/ once and two scripts stopped starting unnoticed)."""
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / name), "--help"],
                         capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert out.returncode == 0 and "usage" in out.stdout.lower(), out.stderr[-1000:]


@pytest.mark.slow
def test_control_targets():
    r = bench("control.py")
    assert r["one_sample"]["closed_loop_ratio"] <= 3 and r["one_sample"]["states"] >= 50
    c = r["campaign"]
    assert c["samples"] == 512 and c["submitter_peak_gb"] < 2
    assert len(c["worker_peak_gb"]) == 2 and max(c["worker_peak_gb"]) < 2


@pytest.mark.slow
def test_design_targets():
    """100 designs of 256 samples at 30 flight states within 5 minutes on 2 cores (the
    freeze and every design); the same scores on one thread or two."""
    r = bench("design.py")
    assert r["designs"] == 100 and r["samples"] == 256 and r["states"] == 30
    assert r["study_seconds"] <= r["target_seconds"]


@pytest.mark.slow
def test_transient_targets():
    """The vehicle in time: one vehicle lift-off to burnout within 1 s on one core, 512
    samples within 60 s on two, the time-domain margins within 15 s; the margins each
    at least the frozen minimum they are reported beside (docs/simulate.md)."""
    r = bench("transient.py")
    assert r["met"], r["rows"]
    assert r["margins"]["gain_high"] > 8.69 and r["margins"]["gain_low"] < -7.27
