"""``lvstab demo``: the main job on the built-in default vehicle, end to end."""

import json
import os

import pytest

from tests.workflows.test_cli import lvstab


def test_demo_runs_the_main_job_end_to_end(tmp_path):
    """The main job at a small size: campaign, surrogate, report, headline numbers."""
    out_dir = tmp_path / "demo"
    out = lvstab("demo", "--samples", "32", "--out", str(out_dir), "--json")
    assert out.returncode == 0, out.stderr
    r = json.loads(out.stdout)
    assert r["report"] == str(out_dir / "report" / "index.html")
    assert (out_dir / "report" / "index.html").is_file()
    assert 0 <= r["p_failure_ci"][0] <= r["p_failure"] <= r["p_failure_ci"][1] <= 1
    assert r["nominal_onset"] == pytest.approx(1.0525, abs=5e-4)  # the full model's, 4 digits
    assert [f["model"] for f in r["model_forms"]] == ["paper", "consistent-loads", "body-frame"]
    assert "lvstab demo: training the surrogate" in out.stderr  # progress, not on stdout
    assert r["rare_events"]["converged"] and r["rare_events"]["beta"] > 0
    text = lvstab("demo", "--samples", "32", "--out", str(out_dir))  # complete: read back
    assert text.returncode == 0, text.stderr
    assert "nothing to recompute" in text.stderr and "training" not in text.stderr
    lines = text.stdout.splitlines()
    assert lines[-1].startswith("  rare events: FORM beta ") and "importance sampling" in lines[-1]
    assert lines[1].endswith(f"surrogate-assisted {r['p_failure_surrogate']:.4f} "
                             f"[{r['p_failure_surrogate_ci'][0]:.4f}, "
                             f"{r['p_failure_surrogate_ci'][1]:.4f}]")
    # a part newer than the report (a resumed or repaired campaign): written again
    from workflows.reports.demo import _done

    page = out_dir / "report" / "index.html"
    assert _done(out_dir, page)
    part = next((out_dir / "results").glob("part-*.parquet"))
    later = page.stat().st_mtime + 10
    os.utime(part, (later, later))
    assert not _done(out_dir, page)


RMSE_BAND = (8e-5, 1.2e-4)
"""The demo's surrogate test RMSE across machines (Mach; README "The demo"): float32
training is deterministic on one CPU, not across CPUs (1.05e-4 on this release's
machine, 9.23e-5 on another x86-64 machine), so the README gives a band and this test
holds it; the
seeded campaign's onsets are the same on any machine to the FE model's round-off."""


def test_the_demo_surrogates_test_rmse_lies_in_the_readmes_band(tmp_path):
    """The demo's own campaign (the built-in default, 512 samples) and its surrogate as
    ``lvstab demo`` trains it: the test RMSE lies in the band the README states, the
    coverage of the 95 % intervals near 0.95 (binomial, 3.5 standard errors of the test
    split's size)."""
    import re
    from pathlib import Path

    from workflows.campaigns.config import default_campaign
    from workflows.campaigns.lifecycle import run
    from workflows.studies.surrogate_jobs import train_campaign

    readme = (Path(__file__).parents[2] / "README.md").read_text()
    low, high = (float(x) for x in re.search(r"between (\S+) and (\S+) Mach", readme).groups())
    assert (low, high) == RMSE_BAND
    config = default_campaign()
    assert config.design.samples == 512
    run(config, tmp_path / "demo", workers=2, progress=False)
    report, _ = train_campaign(tmp_path / "demo")
    assert low <= report.test.rmse <= high
    n = report.splits["test"]
    assert abs(report.test.coverage95 - 0.95) <= 3.5 * (0.95 * 0.05 / n) ** 0.5
