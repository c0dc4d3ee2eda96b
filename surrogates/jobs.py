"""The surrogate's jobs on campaign directories: train, refine, verified reliability.

Each is one function the command line calls. Finite element runs made here
(refinement rounds, verification of the surrogate's uncertain band) are campaigns
of their own inside the campaign directory, so they are stored, resumable and
hashed like any other.
"""

from pathlib import Path

import numpy as np
import pandas as pd

from lvstab.errors import InputError
from surrogates.model import OnsetSurrogate, Settings, train
from surrogates.refine import rounds, select
from uq.estimators import clopper_pearson, failures
from uq.reliability import surrogate_failure_probability
from workflows.campaign import Campaign, create, execute, open_campaign


def model_path(campaign_dir: str | Path, out: str | Path | None = None) -> Path:
    return Path(out) if out is not None else Path(campaign_dir) / "surrogate"


def all_results(campaign: Campaign) -> pd.DataFrame:
    """The campaign's runs and those of its refinement rounds."""
    frames = [campaign.results()]
    frames += [open_campaign(r).results() for r in rounds(campaign.path)]
    return pd.concat(frames, ignore_index=True)


def train_campaign(path: str | Path, out: str | Path | None = None, *,
                   test: str | Path | None = None, settings: Settings | None = None) -> dict:
    """Train on a campaign (and its refinement rounds); save; return the metrics."""
    campaign = open_campaign(path)
    if campaign.missing():
        raise InputError(f"{path}: the campaign is incomplete; resume it before training")
    model, report = train(all_results(campaign), campaign.config, settings,
                          campaign_hash=campaign.manifest["config_hash"])
    out = model_path(path, out)
    if test is not None:
        report["separate_test"] = evaluate_on(model, open_campaign(test))
        model.metadata["metrics"] = report
    model.save(out)
    return {**report["test"], "rmse_quadratic": report["rmse_quadratic"],
            "rmse_gp": report["rmse_gp"], "splits": report["splits"],
            **({"separate_test": report["separate_test"]} if test is not None else {}),
            "model": str(out)}


def evaluate_on(model: OnsetSurrogate, campaign: Campaign) -> dict:
    """Metrics on another campaign's observed onsets (never used in training)."""
    from surrogates.model import metrics

    results = campaign.results()
    ok = results[(results["status"] == "ok") & ~results["censored"]]
    pred = model.predict(ok)
    return metrics(ok["onset_mach"].to_numpy(), pred["onset_mean"].to_numpy(),
                   pred["onset_std"].to_numpy())


def fe_onsets(campaign: Campaign, name: str, frame: pd.DataFrame, client) -> np.ndarray:
    """Onset Mach of ``frame``'s samples by the FE model, stored as a campaign at
    ``campaign/name`` (censored runs: +inf; failed solves: NaN)."""
    target = campaign.path / name
    sub = open_campaign(target) if (target / "manifest.json").is_file() else create(
        campaign.config, target, samples=frame, vehicle=campaign.vehicle)
    if sub.missing():
        sub = execute(sub, client, progress=False)
    r = sub.results().sort_values("sample")
    onset = np.where(r["censored"], np.inf, r["onset_mach"].to_numpy(float))
    return np.where(r["status"].eq("ok"), onset, np.nan)


def reliability(path: str | Path, client, *, model: str | Path | None = None,
                n: int = 10**6, max_verify: int = 256, seed: int = 1) -> dict:
    """Surrogate-assisted ``P(onset < M_req)`` beside the plain Monte Carlo estimate."""
    campaign = open_campaign(path)
    surrogate = OnsetSurrogate.load(model_path(path, model))
    verify = lambda frame: fe_onsets(campaign, f"verify/seed-{seed}", frame, client)  # noqa: E731
    out = surrogate_failure_probability(surrogate, campaign.config, n=n, seed=seed,
                                        verify=verify, max_verify=max_verify)
    r = campaign.results()
    ok = r[r["status"] == "ok"]
    k = int(failures(ok["onset_mach"], ok["censored"], campaign.config.m_req).sum())
    out["plain_monte_carlo"] = {"n": len(ok), "failed": k, "p_failure": k / len(ok),
                                "p_failure_ci": list(clopper_pearson(k, len(ok)))}
    return out


def refine(path: str | Path, budget: int, client, *, model: str | Path | None = None,
           n: int = 200_000) -> dict:
    """One round of active learning; the estimate and interval before and after."""
    if budget < 1:
        raise InputError(f"--budget: expected an integer >= 1, got {budget}")
    campaign = open_campaign(path)
    mpath = model_path(path, model)
    if not (mpath / "metadata.json").is_file():
        train_campaign(path, mpath)
    before = OnsetSurrogate.load(mpath)
    k = len(rounds(campaign.path))
    chosen = select(before, campaign.config, budget, seed=11 + k)
    fe_onsets(campaign, f"refine/round-{k:03d}", chosen, client)
    estimate_before = surrogate_failure_probability(before, campaign.config, n=n, seed=5)
    metrics = train_campaign(path, mpath)
    after = OnsetSurrogate.load(mpath)
    estimate_after = surrogate_failure_probability(after, campaign.config, n=n, seed=5)
    return {"round": k, "added_runs": int(budget), "runs_total": len(all_results(campaign)),
            "before": _estimate(estimate_before), "after": _estimate(estimate_after),
            "test": metrics}


def _estimate(r: dict) -> dict:
    """The surrogate-only estimate: below-band share, band share as its uncertainty."""
    return {"p_surrogate": r["p_surrogate"], "p_failure_ci": r["p_failure_ci"],
            "band": r["p_band"]}
