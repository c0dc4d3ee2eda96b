"""The report's modal-test section: a campaign drawn from a calibration's posterior
beside its prior campaign (docs/calibration.md).

``P(onset < M_req)`` and the onset distribution under the prior (the campaign the
calibration named with ``--library``, if any) and under the posterior (this
campaign), the calibration's diagnostics (effective sample size, R-hat, acceptance)
and the measured against the predicted modes.
"""

import json
from pathlib import Path

import numpy as np

from uq.estimators import clopper_pearson, failures
from workflows.campaigns.columns import onsets
from workflows.reports import plots


def probability(results, m_req: float) -> dict:
    """``P(onset < M_req)`` of a campaign's results with its Clopper-Pearson interval."""
    ok = results[results["status"] == "ok"]
    fail = failures(ok["onset_mach"].to_numpy(float), ok["censored"].to_numpy(bool), m_req)
    low, high = clopper_pearson(int(fail.sum()), len(ok))
    return {"n": len(ok), "n_below": int(fail.sum()),
            "p_failure": float(fail.mean()) if len(ok) else float("nan"),
            "p_failure_ci": [low, high]}


def calibration_section(campaign, out: Path) -> dict | None:
    """The section's numbers (and ``out/calibration-onsets.png``) for a campaign with
    ``design.method: posterior``; ``None`` for any other."""
    from workflows.campaigns.directory import open_campaign

    config = campaign.config
    if config.design.method != "posterior":
        return None
    source = Path(campaign.manifest.get("posterior", {}).get("path", config.design.path))
    calibration_path = source.parent / "calibration.json"
    if not calibration_path.is_file():
        return {"found": False, "path": str(calibration_path)}
    cal = json.loads(calibration_path.read_text())
    results = campaign.results()
    section = {"found": True, "path": str(calibration_path), "m_req": config.m_req,
               "posterior": probability(results, config.m_req),
               "inputs": cal["inputs"], "prior_inputs": cal["prior"],
               "posterior_inputs": cal["posterior"], "ess": cal["ess"], "rhat": cal["rhat"],
               "acceptance": cal["acceptance"], "converged": cal["converged"],
               "sampler": cal["sampler"], "modes": _modes(cal), "prior": None}
    series = {"posterior": onsets(results)}
    prior_dir = cal.get("prior_campaign")
    if prior_dir and (Path(prior_dir) / "manifest.json").is_file():
        prior = open_campaign(prior_dir).results()
        section["prior"] = probability(prior, config.m_req)
        section["prior_campaign"] = prior_dir
        series = {"prior": onsets(prior), **series}
    series = {k: v[~np.isnan(v)] for k, v in series.items()}
    plots.prior_posterior_onsets(series, config.m_req, out / "calibration-onsets.png")
    return section


def _modes(cal: dict) -> list[dict]:
    """Each measured mode: measured, prior and posterior predicted frequency, its MAC."""
    macs = {m["mode"]: m for m in cal["mac"]["posterior_mean"]}
    rows = []
    for pr, po in zip(cal["predictive"]["prior"], cal["predictive"]["posterior"], strict=True):
        m = macs[po["mode"]]
        rows.append({"mode": po["mode"], "measured_hz": po["measured_hz"],
                     "std_hz": po["std_hz"], "prior_hz": pr["model"]["mean"],
                     "prior_std_hz": pr["model"]["std"], "posterior_hz": po["model"]["mean"],
                     "posterior_std_hz": po["model"]["std"], "mac": m.get("mac"),
                     "ambiguous": m["ambiguous"], "reasons": m["reasons"]})
    return rows
