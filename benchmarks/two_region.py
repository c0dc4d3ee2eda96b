"""The two-region FE case: a closed loop that fails two ways, in two input directions.

The built-in controlled vehicle (``default-controlled``) with an uncertain rate gyro
station, actuator bandwidth and stiffness (``two-region.yaml`` beside this file), at
``m_req = 2.0``. Its closed loop is stable over the whole sweep at the nominal inputs
and goes unstable below Mach 2 in two separate regions (scripts/branch_scan.py shows
the map): the gyro moved aft toward the first bending mode's slope node (the bending
branch, phase stabilised nominally, turns unstable), or a slow actuator (the rigid-body
pitch loop loses its phase). Each region holds about half of the failure probability,
so one design point's answer is off by a factor of two.

- ``auto`` on the FE model (design points, mixture importance sampling, the check);
- importance sampling at FORM's one design point, for contrast;
- the reference: an onset surrogate trained on FE runs of a design twice as wide as the
  campaign's distribution (so both regions are inside its domain), a Monte Carlo of
  ``--mc`` samples of it, and the FE model on the samples its 95 % band cannot decide
  (:func:`uq.reliability.surrogate_failure_probability`); a few hundred of the samples
  it decides (failures, and safe ones near the requirement) run on the FE model too.

Usage: python benchmarks/two_region.py [--json] [--train N] [--mc N] [--workers N]
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parents[1]))

import numpy as np

CAMPAIGN = Path(__file__).with_name("two-region.yaml")
WIDEN = 2.0  # the training design's standard deviations, times the campaign's
NEAR = 0.5  # Mach: the surrogate's "safe" samples this close to the requirement are checked


def config():
    """The two-region campaign (:data:`CAMPAIGN`) and its base folder."""
    from workflows.campaigns.config import load_campaign

    return load_campaign(CAMPAIGN)


def widened(config, factor: float = WIDEN):
    """The campaign with every normal input's standard deviation times ``factor``: the
    surrogate's training design, wide enough to hold both failure regions."""
    from workflows.campaigns.config import CampaignConfig

    data = config.normalised()
    for entry in data["parameters"].values():
        if entry["dist"] != "normal":
            raise ValueError("widened: the two-region campaign's inputs are normal")
        entry["std"] *= factor
    return CampaignConfig.model_validate(data)


def reference(config, client, *, train: int = 1500, mc: int = 4 * 10**6,
              max_verify: int = 1000, seed: int = 7, check_below: int = 300) -> dict:
    """The surrogate Monte Carlo reference, verified by the FE model in its band; and
    ``check_below`` of the samples the surrogate calls failures outright (below its
    band) run on the FE model too: the share that fails is the reference's own check
    (it counts them all as failures), and as many of those it calls safe outright
    within :data:`NEAR` Mach of its band's edge (it counts none as failures)."""
    from surrogates.training import Settings
    from surrogates.training import train as fit
    from uq.model import Z95
    from uq.reliability import surrogate_failure_probability
    from workflows.studies.limit_states import FiniteElementOnsets

    wide = widened(config)
    start = time.perf_counter()
    x = wide.space.sample(train, method="lhs", seed=seed)
    results = FiniteElementOnsets(wide, client)(x)
    t_runs = time.perf_counter() - start
    start = time.perf_counter()
    surrogate, report = fit(results, wide.space, Settings(baselines=False, seed=seed))
    t_train = time.perf_counter() - start
    fe = FiniteElementOnsets(config, client)
    start = time.perf_counter()
    estimate = surrogate_failure_probability(surrogate, config.space, config.m_req, n=mc,
                                             seed=seed + 1, verify=fe.onset,
                                             max_verify=max_verify)
    t_mc = time.perf_counter() - start
    rng = np.random.default_rng(seed + 1)  # the estimate's own samples, drawn again
    x = config.space.sample(mc, method="mc", seed=rng)
    pred = surrogate.predict(x)
    mean, std = np.asarray(pred.mean, dtype=float), np.asarray(pred.std, dtype=float)
    below = np.flatnonzero(mean + Z95 * std < config.m_req)
    near = np.flatnonzero((mean - Z95 * std > config.m_req)
                          & (mean - Z95 * std < config.m_req + NEAR))
    picker = np.random.default_rng(seed + 2)
    pick = picker.choice(below, min(check_below, below.size), replace=False)
    below_failed = int(np.sum(fe.onset(x[pick]) < config.m_req))
    safe = picker.choice(near, min(check_below, near.size), replace=False)
    near_failed = int(np.sum(fe.onset(x[safe]) < config.m_req))
    return {"p": estimate.p_failure, "ci": list(estimate.p_failure_ci), "samples": mc,
            "below_checked": int(pick.size), "below_failed": below_failed,
            "near_safe_checked": int(safe.size), "near_safe_failed": near_failed,
            "p_below": below.size / mc, "p_near_safe": near.size / mc,
            "training_runs": train, "verified": estimate.verified,
            "band_failed": estimate.band_failed, "p_band": estimate.p_band,
            "out_of_domain": estimate.out_of_domain, "test_rmse": report.test.rmse,
            "seconds": {"training_runs": t_runs, "training": t_train, "mc": t_mc}}


def run(client, *, train: int = 1500, mc: int = 4 * 10**6) -> dict:
    """``auto`` and one-point importance sampling against the reference."""
    from workflows.studies.rare_events import reliability

    campaign, base = config()
    start = time.perf_counter()
    auto = reliability(campaign, "auto", client, base=base)
    t_auto = time.perf_counter() - start
    start = time.perf_counter()
    one = reliability(campaign, "is", client, base=base)
    t_is = time.perf_counter() - start
    ref = reference(campaign, client, train=train, mc=mc)
    points = auto.estimate.details["design_points"]
    e, o = auto.estimate, one.estimate
    return {
        "m_req": campaign.m_req, "names": list(campaign.names), "reference": ref,
        "auto": {"p": e.p_failure, "ci": list(e.ci), "fe_calls": auto.n_fe,
                 "used": e.details["used"], "design_points": points,
                 "physical_design_points": [
                     dict(zip(campaign.names, map(float, campaign.space.from_standard_normal(
                         np.array(p["u"]))[0]), strict=True)) for p in points],
                 "covers_reference": bool(e.ci[0] <= ref["p"] <= e.ci[1]),
                 "ratio": e.p_failure / ref["p"], "seconds": t_auto},
        "one_point_is": {"p": o.p_failure, "ci": list(o.ci), "fe_calls": one.n_fe,
                         "design_point": one.design_point,
                         "covers_reference": bool(o.ci[0] <= ref["p"] <= o.ci[1]),
                         "ratio": o.p_failure / ref["p"], "seconds": t_is},
    }


def rows(result: dict) -> list[tuple[str, str]]:
    """The printed table's rows."""
    ref, a, o = result["reference"], result["auto"], result["one_point_is"]
    out = [(f"reference: surrogate MC ({ref['samples']:.0e}), {ref['verified']} FE-verified",
            f"{ref['p']:.3e} [{ref['ci'][0]:.3e}, {ref['ci'][1]:.3e}]"),
           ("  its sure failures checked by FE: failing",
            f"{ref['below_failed']} of {ref['below_checked']}"),
           (f"  its sure safe within {NEAR} Mach checked by FE: failing",
            f"{ref['near_safe_failed']} of {ref['near_safe_checked']}"),
           ("auto: P_f [95 %], FE onsets",
            f"{a['p']:.3e} [{a['ci'][0]:.3e}, {a['ci'][1]:.3e}], {a['fe_calls']}"),
           ("auto: design points (beta)",
            ", ".join(f"{p['beta']:.2f}" for p in a["design_points"]))]
    for point in a["physical_design_points"]:
        out.append(("  at", ", ".join(f"{k}={v:.4g}" for k, v in point.items())))
    out += [("auto / reference, covered", f"{a['ratio']:.3f}, {a['covers_reference']}"),
            ("IS at one design point: P_f [95 %]",
             f"{o['p']:.3e} [{o['ci'][0]:.3e}, {o['ci'][1]:.3e}], {o['fe_calls']}"),
            ("IS one point / reference, covered", f"{o['ratio']:.3f}, {o['covers_reference']}")]
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--train", type=int, default=1500, help="FE runs the surrogate learns")
    parser.add_argument("--mc", type=int, default=4 * 10**6, help="surrogate MC samples")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()

    from distributed import Client

    from workflows.campaigns.cluster import local_cluster

    with local_cluster(args.workers) as cluster, Client(cluster) as client:
        result = run(client, train=args.train, mc=args.mc)
    if args.json:
        print(json.dumps(result))
        return
    print(f"two-region campaign ({CAMPAIGN.name}), m_req = {result['m_req']}, "
          f"{args.workers} workers")
    for name, value in rows(result):
        print(f"{name:<52} {value}")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
