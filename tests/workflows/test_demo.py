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
