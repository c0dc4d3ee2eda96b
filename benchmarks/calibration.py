"""Calibration benchmark, one run (docs/calibration.md).

1. Test-article eigen-solutions per second on the default mesh (114 dof), batched as
   the sampler asks for them (``--batch``, default 8: half of 16 walkers) and in a
   large batch (512), frequencies only and with shapes at 6 stations, one thread and
   two (target: >= 500 per second on 2 cores).
2. The wall time of a calibration of the default prior's stiffness_scale together
   with both stages' E/rho (lognormal, 8 %) on a synthetic two-mode test, run until
   every input's effective sample size reaches 400.

Usage: python benchmarks/calibration.py [--json] [--batch N] [--repeats N]
"""

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parents[1]))

import numpy as np
import torch


def solutions_per_second(batch: int, repeats: int, threads: int, stations) -> float:
    from fem.flight.definition.vehicle import default_vehicle
    from fem.flight.studies.modal_survey import Article

    torch.set_num_threads(threads)
    article = Article.of(default_vehicle())
    lm = 0.05 * np.random.default_rng(0).standard_normal((batch, article.n_elem))
    article.modes(lm, 2, stations)  # warm: the factor and the whitened elements
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        article.modes(lm, 2, stations)
        best = min(best, time.perf_counter() - start)
    return batch / best


def calibration() -> dict:
    from fem.flight.ascent.variants import with_values
    from fem.flight.definition.vehicle import default_vehicle
    from lvstab.schema import validate
    from workflows.campaigns.config import CampaignConfig
    from workflows.campaigns.directory import resolve_vehicle
    from workflows.campaigns.modal_test import ModalTest, synthetic_test
    from workflows.studies.calibration import calibrate

    stage = {"dist": "lognormal", "mean": 1.0, "std": 0.08, "scale": True}
    config = validate(CampaignConfig, {
        "parameters": {"stiffness_scale": {"dist": "normal", "mean": 1.0, "std": 0.05},
                       "segments/stage 1/E_over_rho": stage,
                       "segments/stage 2/E_over_rho": stage}})
    v = default_vehicle()
    nominal = next(s for s in v.spec.segments if s.name == "stage 1").E_over_rho
    truth = with_values(v, {"segments/stage 1/E_over_rho": 1.08 * nominal})
    test = validate(ModalTest, synthetic_test(truth, modes=2, std_hz=0.05, seed=3))
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        r = calibrate(config, resolve_vehicle(config, None), test, Path(tmp) / "cal",
                      target_ess=400)
        wall = time.perf_counter() - start
    s = r["sampler"]
    return {"wall_s": wall, "sampler_s": s["seconds"], "evaluations": s["evaluations"],
            "evaluations_per_s": s["evaluations"] / s["seconds"], "walkers": s["walkers"],
            "steps": s["steps"], "burn": s["burn"], "min_ess": min(r["ess"].values()),
            "max_rhat": max(r["rhat"].values()), "converged": r["converged"],
            "acceptance": r["acceptance"]["mean"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--batch", type=int, default=8)
    parser.add_argument("--repeats", type=int, default=20)
    args = parser.parse_args()
    stations = [0.0, 8.0, 16.0, 24.0, 32.0, 40.0]
    rates = {}
    for threads in (1, 2):
        for batch in (args.batch, 512):
            for label, where in (("frequencies", None), ("shapes", stations)):
                rates[f"{label}, batch {batch}, {threads} thread(s)"] = solutions_per_second(
                    batch, max(2, args.repeats * args.batch // batch), threads, where)
    torch.set_num_threads(2)
    cal = calibration()
    result = {"eigen_solutions_per_s": rates, "calibration": cal,
              "targets": {"eigen_solutions_per_s": 500, "min_ess": 400}}
    if args.json:
        print(json.dumps(result))
        return
    print(f"{'test-article eigen-solutions per second':<48} {'value':>10}  target")
    for label, rate in rates.items():
        print(f"  {label:<46} {rate:>10.0f}  >= 500")
    print(f"{'calibration to ESS 400 per input, 3 inputs (s)':<48} {cal['wall_s']:>10.1f}")
    print(f"  {'of it the sampler (s)':<46} {cal['sampler_s']:>10.1f}")
    print(f"  {'likelihood evaluations':<46} {cal['evaluations']:>10d}")
    print(f"  {'smallest ESS / largest R-hat':<46} {cal['min_ess']:>6.0f} / {cal['max_rhat']:.3f}")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
