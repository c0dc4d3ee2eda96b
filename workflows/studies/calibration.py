"""Learning a campaign's stiffness from a modal test (docs/calibration.md).

The prior is the campaign's own for its stiffness inputs
(:func:`workflows.campaigns.config.stiffness_inputs`); the other inputs keep their
prior. The likelihood of the test: :mod:`workflows.studies.likelihood`.

:func:`calibrate` samples the posterior (:func:`uq.bayes.sample_posterior`) and writes
``posterior.parquet`` and ``calibration.json``; :func:`library` ranks a finished
campaign's samples by their misfit to a test from their recorded test-article
frequencies and reweights them to the posterior where the weights allow.
"""

import time
from pathlib import Path

import numpy as np
import pandas as pd

from lvstab.errors import InputError, StorageError
from lvstab.storage import atomic_directory, write_json
from lvstab.threads import one_thread
from uq.bayes import Posterior, reweight, sample_posterior, summary
from uq.estimators import clopper_pearson
from workflows.campaigns.config import CampaignConfig
from workflows.campaigns.modal_test import ModalTest, build_article
from workflows.studies.likelihood import (
    PREDICTIVE,
    QUANTILES,
    Likelihood,
    StiffnessMap,
    likelihood,
    pairing,
    predictive,
)

ESS_FLOOR = 50  # effective samples a reweighted library needs


def prior_summary(config: CampaignConfig, names: list[str]) -> dict:
    """Mean, std and 5/50/95 % quantiles of each input's prior marginal."""
    space = config.space
    out = {}
    for name in names:
        f = space.frozen[space.names.index(name)]
        q = f.ppf(np.array(QUANTILES))
        out[name] = {"mean": float(f.mean()), "std": float(f.std()), "q05": float(q[0]),
                     "q50": float(q[1]), "q95": float(q[2])}
    return out


def thinned(post: Posterior, samples: int | None) -> np.ndarray:
    """Indices of ``samples`` rows spread evenly over the flattened chains (all: None)."""
    n = post.values.shape[0]
    if samples is None or samples >= n:
        return np.arange(n)
    return np.unique(np.linspace(0, n - 1, samples).round().astype(int))


def calibrate(config: CampaignConfig, vehicle_spec: dict, test: ModalTest, out: str | Path,
              *, base: Path | None = None, test_base: Path | None = None,
              samples: int | None = None, seed: int | None = None, target_ess: float = 400.0,
              max_steps: int = 20000, library_dir: str | Path | None = None,
              progress=None) -> dict:
    """Sample the posterior of ``config``'s stiffness inputs given ``test`` and write
    ``out/posterior.parquet`` and ``out/calibration.json`` (atomically: the directory
    whole or nothing); with ``library_dir`` (a finished campaign of this prior) also its
    reweighting (:func:`library`) and the prior campaign's path, for the report."""
    config = config.bound(vehicle_spec)
    like = likelihood(config, vehicle_spec, test, test_base)
    out = Path(out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise StorageError(f"{out}: exists and is not empty")
    lib = None
    if library_dir is not None:
        lib = library(library_dir, test, test_base)
    names = list(like.stiffness.names)
    space = config.space.subspace(names)
    seed = config.design.seed if seed is None else int(seed)
    started = time.perf_counter()
    with one_thread():  # small batches: one thread is as fast, and shares the machine
        post = sample_posterior(like, space, seed=seed, target_ess=target_ess,
                                max_steps=max_steps, progress=progress)
    seconds = time.perf_counter() - started
    keep = thinned(post, samples)
    steps, walkers = post.z.shape[:2]
    frame = pd.DataFrame(post.values[keep], columns=names)
    frame["log_likelihood"] = post.log_likelihood[keep]
    frame["step"] = keep // walkers + post.burn
    frame["walker"] = keep % walkers
    prior_x = space.from_unit(np.full((1, len(names)), 0.5))[0]  # the prior medians
    post_mean = post.values.mean(axis=0)
    result = {
        "inputs": names,
        "prior": prior_summary(config, names),
        "posterior": {n: summary(post.values[:, j]) for j, n in enumerate(names)},
        "ess": dict(zip(names, post.ess.tolist(), strict=True)),
        "rhat": dict(zip(names, post.rhat.tolist(), strict=True)),
        "acceptance": {"mean": float(post.acceptance.mean()),
                       "min": float(post.acceptance.min()),
                       "max": float(post.acceptance.max())},
        "converged": post.converged, "target_ess": target_ess,
        "sampler": {"name": "emcee ensemble (stretch move)", "walkers": int(walkers),
                    "burn": int(post.burn), "steps": int(steps),
                    "evaluations": int(post.evaluations), "seconds": round(seconds, 2),
                    "seed": seed},
        "mac": {"prior_median": pairing(like, prior_x),
                "posterior_mean": pairing(like, post_mean)},
        "predictive": {"prior": predictive(like, space.sample(PREDICTIVE, method="mc",
                                                              seed=seed), seed),
                       "posterior": predictive(like, post.values[thinned(post, PREDICTIVE)],
                                               seed)},
        "test": test.model_dump(mode="json", exclude_none=True),
        "article": test.article_key(),
        "campaign": config.normalised(),
        "samples": len(keep),
        "library": lib,
        "prior_campaign": None if library_dir is None else str(Path(library_dir).resolve()),
        "versions": _versions(),
    }
    _write(out, frame, result)
    return result


def _versions() -> dict:
    from workflows.campaigns.directory import _versions as versions

    return versions()


def _write(out: Path, frame: pd.DataFrame, result: dict) -> None:
    with atomic_directory(out) as staging:
        frame.to_parquet(staging / "posterior.parquet", index=False)
        write_json(staging / "calibration.json", result)


def library(path: str | Path, test: ModalTest, test_base: Path | None = None, *,
            top: int = 10, floor: int = ESS_FLOOR) -> dict:
    """A finished campaign's samples ranked by their misfit to ``test`` (``chi2 = -2 log
    L`` of the frequencies the campaign recorded; shapes are not recorded) and, where
    the importance weights' effective sample size reaches ``floor``, the campaign
    reweighted to the posterior: the stiffness inputs' posterior mean, std and
    quantiles and ``P(onset < M_req)`` with an interval at the effective sample size."""
    from uq.estimators import failures
    from workflows.campaigns.columns import onsets, test_frequency_columns
    from workflows.campaigns.directory import open_campaign

    campaign = open_campaign(path)
    config = campaign.config
    record = config.test_article
    if record is None:
        raise InputError(f"--library: {path}: the campaign records no test-article "
                         "frequencies (made before they were recorded, or with "
                         "test_article: null)")
    if record.key() != test.article_key():
        raise InputError(f"--library: {path}: the campaign's test article "
                         f"{record.key()} is not the test's {test.article_key()}")
    if test.highest > record.modes:
        raise InputError(f"modes: the campaign records modes 1..{record.modes}, the test "
                         f"measures mode {test.highest}")
    from fem.flight.definition.spec import VehicleSpec
    from fem.flight.definition.vehicle import Vehicle

    vehicle = Vehicle(VehicleSpec.model_validate(campaign.vehicle))
    stiffness = StiffnessMap.of(config, vehicle)  # none to calibrate: refused here
    like = Likelihood(test, build_article(test, test_base, vehicle), stiffness)
    names = list(stiffness.names)
    results = campaign.results()
    if len(results) < len(campaign.samples):
        raise InputError(f"--library: {path}: {len(campaign.samples) - len(results)} samples "
                         "not computed yet (lvstab campaign resume)")
    f = results[list(test_frequency_columns(record.modes))].to_numpy(dtype=float)
    ll = like.of_frequencies(f)
    order = np.argsort(-ll, kind="stable")
    ranking = [{"sample": int(results["sample"].iloc[i]), "chi2": float(-2 * ll[i]),
                **{n: float(results[n].iloc[i]) for n in names}} for i in order[:top]]
    w = reweight(ll)
    out = {"campaign": str(Path(path).resolve()), "samples": len(results),
           "ranking": ranking, "ess": w.ess, "floor": floor}
    if w.ess < floor:
        out["refused"] = (f"the weights' effective sample size {w.ess:.1f} is below "
                          f"{floor}: the test is too informative for this campaign's "
                          "samples; calibrate by MCMC instead")
        return out
    x = results[names].to_numpy(dtype=float)
    fail = failures(results["onset_mach"].to_numpy(float), results["censored"].to_numpy(bool),
                    config.m_req) & np.isfinite(onsets(results))
    p = float(np.sum(w.weights * fail))
    low, high = clopper_pearson(round(p * w.ess), max(1, round(w.ess)))
    out["posterior"] = {n: summary(x[:, j], w.weights) for j, n in enumerate(names)}
    out["mean_std_error"] = {n: float(w.std(x[:, j]) / np.sqrt(w.ess))
                             for j, n in enumerate(names)}
    out["probability"] = {"m_req": config.m_req, "prior": float(fail.mean()),
                          "posterior": p, "posterior_interval": [low, high],
                          "interval": "Clopper-Pearson at the effective sample size"}
    return out
