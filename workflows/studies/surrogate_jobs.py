"""The surrogate's jobs on campaign directories: train, refine, verified reliability.

Each is one function the command line calls. Finite element runs made here
(refinement rounds, verification of the surrogate's uncertain band) are campaigns
of their own inside the campaign directory, so they are stored, resumable and
hashed like any other. Their random choices come from the campaign's named streams
(:mod:`workflows.campaigns.seeds`).
"""

import json
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pandas as pd

from lvstab.errors import InputError
from lvstab.storage import atomic_path
from surrogates.metrics import TrainingReport, metrics
from surrogates.model import KIND, OnsetSurrogate
from surrogates.refine import select
from surrogates.training import Settings, train
from uq.estimators import clopper_pearson, failures
from uq.reliability import VerifiedEstimate, surrogate_failure_probability
from workflows.campaigns.columns import onsets
from workflows.campaigns.lifecycle import Campaign, create, execute, open_campaign
from workflows.campaigns.seeds import stream


def model_path(campaign_dir: str | Path, out: str | Path | None = None,
               target: str = "onset_mach") -> Path:
    """The model's directory: ``out``, or ``DIR/surrogate`` (``DIR/surrogate-<target>``
    for another target than the onset)."""
    if out is not None:
        return Path(out)
    return Path(campaign_dir) / ("surrogate" if target == "onset_mach" else f"surrogate-{target}")


def check_model_target(out: Path) -> None:
    """Refuse, before any training, a target that is not empty and not a model (as
    ``campaign run`` refuses a non-empty ``--out``), or one that cannot be written."""
    try:
        _check_target(out)
    except OSError as exc:
        raise InputError(f"--out: cannot write {str(out)[:200]} "
                         f"({exc.strerror or type(exc).__name__})") from None


def _check_target(out: Path) -> None:
    if out.is_symlink() and not out.exists():
        raise InputError(f"--out: {out} is a dangling symbolic link")
    if out.exists() and not out.is_dir():
        raise InputError(f"--out: {out} exists and is not a directory")
    if out.is_dir() and any(out.iterdir()):
        meta = out / "metadata.json"
        try:
            ours = json.loads(meta.read_text()).get("kind") == KIND
        except (OSError, ValueError, AttributeError):
            ours = False
        if not ours:
            raise InputError(f"--out: {out} exists, is not empty and is not an lvstab "
                             "surrogate; choose a new or empty directory")
    out.mkdir(parents=True, exist_ok=True)
    with atomic_path(out / ".write-test") as tmp:
        tmp.write_text("")
    (out / ".write-test").unlink()


def rounds(campaign_path: Path) -> list[Path]:
    """The refinement rounds of a campaign, in order."""
    base = Path(campaign_path) / "refine"
    return sorted(p for p in base.glob("round-*") if (p / "manifest.json").is_file())


def all_results(campaign: Campaign) -> pd.DataFrame:
    """The campaign's runs and those of its refinement rounds."""
    frames = [campaign.results()]
    frames += [open_campaign(r).results() for r in rounds(campaign.path)]
    return pd.concat(frames, ignore_index=True)


def train_campaign(path: str | Path, out: str | Path | None = None, *,
                   test: str | Path | None = None, settings: Settings | None = None,
                   target: str = "onset_mach") -> tuple[TrainingReport, Path]:
    """Train on a campaign (and its refinement rounds); save; the report and the model's
    directory. Training's split and initial weights come from the campaign's ``train``
    stream unless ``settings`` give a seed. ``target``: any recorded numeric output
    (a controlled vehicle's margins, docs/control.md)."""
    campaign = open_campaign(path)
    if campaign.missing():
        raise InputError(f"{path}: the campaign is incomplete; resume it before training")
    config = campaign.config
    check_model_target(model_path(path, out, target))
    settings = settings or Settings(seed=stream(config.design.seed, "train"))
    model, report = train(all_results(campaign), config.space, settings, metadata={
        "campaign_hash": campaign.manifest["config_hash"], "m_req": float(config.m_req),
        "mach": config.mach.model_dump()}, target=target)
    if test is not None:
        report = replace(report, separate_test=evaluate_on(model, open_campaign(test), target))
        model.metadata["metrics"] = report.as_dict(timing=False)
    out = model_path(path, out, target)
    model.save(out)
    return report, out


def evaluate_on(model: OnsetSurrogate, campaign: Campaign, target: str = "onset_mach"):
    """Metrics on another campaign's observed values of ``target`` (never used in
    training; the onset's censored runs left out)."""
    results = campaign.results()
    ok = results[results["status"] == "ok"]
    if target == "onset_mach":
        ok = ok[~ok["censored"]]
    ok = ok[np.isfinite(ok[target].to_numpy(float))]
    pred = model.predict(ok)
    return metrics(ok[target].to_numpy(), pred.mean, pred.std)


def fe_onsets(campaign: Campaign, name: str, x: np.ndarray, client) -> np.ndarray:
    """Onset Mach of the samples ``x`` (`n x d`, the campaign's parameter order) by the
    FE model, stored as a campaign at ``campaign/name`` (censored runs: +inf; failed
    solves: NaN)."""
    target = campaign.path / name
    frame = pd.DataFrame(x, columns=campaign.config.names)
    sub = open_campaign(target) if (target / "manifest.json").is_file() else create(
        campaign.config, target, samples=frame, vehicle=campaign.vehicle)
    if sub.missing():
        sub = execute(sub, client, progress=False)
    return onsets(sub.results().sort_values("sample"))


@dataclass(frozen=True)
class PlainMonteCarlo:
    """``P(onset < M_req)`` of a campaign's own runs: ``n`` solved, ``n_below`` of them
    with an onset below ``M_req``, the estimate and its Clopper-Pearson interval."""

    n: int
    n_below: int
    p_failure: float
    p_failure_ci: tuple[float, float]

    def as_dict(self) -> dict:
        return {"n": self.n, "n_below": self.n_below, "failed": self.n_below,
                "p_failure": self.p_failure, "p_failure_ci": list(self.p_failure_ci)}


@dataclass(frozen=True)
class Reliability:
    """The surrogate-assisted estimate beside the campaign's plain Monte Carlo one."""

    verified: VerifiedEstimate
    plain: PlainMonteCarlo

    def as_dict(self) -> dict:
        return {**self.verified.as_dict(), "plain_monte_carlo": self.plain.as_dict()}


def plain_estimate(campaign: Campaign) -> PlainMonteCarlo:
    r = campaign.results()
    ok = r[r["status"] == "ok"]
    k = int(failures(ok["onset_mach"], ok["censored"], campaign.config.m_req).sum())
    return PlainMonteCarlo(len(ok), k, k / len(ok), clopper_pearson(k, len(ok)))


def reliability(path: str | Path, client, *, model: str | Path | None = None,
                n: int = 10**6, max_verify: int = 256) -> Reliability:
    """Surrogate-assisted ``P(onset < M_req)`` beside the plain Monte Carlo estimate;
    the samples and the verified subset come from the campaign's ``verify`` stream."""
    campaign = open_campaign(path)
    surrogate = OnsetSurrogate.load(model_path(path, model))
    seed = stream(campaign.config.design.seed, "verify")
    verify = lambda x: fe_onsets(campaign, f"verify/seed-{seed}", x, client)  # noqa: E731
    estimate = surrogate_failure_probability(surrogate, campaign.config.space,
                                             campaign.config.m_req, n=n, seed=seed,
                                             verify=verify, max_verify=max_verify)
    return Reliability(estimate, plain_estimate(campaign))


@dataclass(frozen=True)
class Refinement:
    """One round of active learning: the estimate before and after, the retrained
    model's test metrics."""

    round: int
    added_runs: int
    runs_total: int
    before: VerifiedEstimate
    after: VerifiedEstimate
    test: dict

    def as_dict(self) -> dict:
        def brief(e: VerifiedEstimate) -> dict:  # the surrogate-only estimate and its band
            return {"p_surrogate": e.p_surrogate, "p_failure_ci": list(e.p_failure_ci),
                    "band": e.p_band}
        return {"round": self.round, "added_runs": self.added_runs,
                "runs_total": self.runs_total, "before": brief(self.before),
                "after": brief(self.after), "test": self.test}


def refine(path: str | Path, budget: int, client, *, model: str | Path | None = None,
           n: int = 200_000) -> Refinement:
    """One round of active learning; the estimate and interval before and after."""
    if budget < 1:
        raise InputError(f"--budget: expected an integer >= 1, got {budget}")
    campaign = open_campaign(path)
    config = campaign.config
    mpath = model_path(path, model)
    if not (mpath / "metadata.json").is_file():
        train_campaign(path, mpath)
    before = OnsetSurrogate.load(mpath)
    k = len(rounds(campaign.path))
    root = config.design.seed
    chosen = select(before, config.space, config.m_req, budget,
                    seed=stream(root, f"refine/{k}"))
    fe_onsets(campaign, f"refine/round-{k:03d}", chosen, client)
    estimate_seed = stream(root, "refine")
    estimate_before = surrogate_failure_probability(before, config.space, config.m_req, n=n,
                                                    seed=estimate_seed)
    report, _ = train_campaign(path, mpath)
    after = OnsetSurrogate.load(mpath)
    estimate_after = surrogate_failure_probability(after, config.space, config.m_req, n=n,
                                                   seed=estimate_seed)
    return Refinement(k, int(budget), len(all_results(campaign)), estimate_before,
                      estimate_after, report.test.as_dict())
