"""Rare-event benchmark: the default campaign with ``m_req = 0.65`` (P_f of order 1e-6).

On a local cluster of 2 workers, with the FE model only (no surrogate):

- FORM with the onset's gradients: its FE onset evaluations (target <= 50);
- SORM from it, with the curvatures (the limit state's nonlinearity);
- importance sampling at FORM's design point and subset simulation: the coefficient
  of variation reached (target <= 10 % for one of them) in at most 2000 FE onsets;
- a reference the benchmark computes itself: importance sampling with 3000 FE onsets
  around the design point, from a stream of its own; the estimates above must fall
  inside its 95 % interval, and FORM and SORM within a factor of 2 of it;
- ``gradient_cost_ratio``: the onset kernel with ``gradient=True`` against without,
  on the default vehicle and 63 perturbed ones, one thread, taking turns (best of 3);
- ``method="auto"`` on the FE model, against the reference, at its default budget and
  at five times it (``auto_budgets``: the interval's width must fall to 0.6 or less);
- ``test_functions``: ``method="auto"`` on the UQ community's reliability test
  functions (uqtestfuns, a dev dependency) against their stored 10^7-sample Monte
  Carlo references (tests/uq/data): estimate, interval, limit-state calls, covered;
  and FORM's limit-state calls with forward differences (target <= 150 on the
  speed-reducer shaft and the damped oscillator);
- ``two_region``: the two-region FE case of benchmarks/two_region.py (a closed loop
  failing with the gyro aft or with a slow actuator): ``auto`` and one-point importance
  sampling against a surrogate Monte Carlo reference verified by the FE model.

Usage: python benchmarks/reliability.py [--json] [--reference N] [--workers N]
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

from benchmarks import two_region
from benchmarks.onset import perturbed

M_REQ = 0.65


def gradient_cost(rounds: int = 3) -> tuple[float, float, float]:
    """Best times of the onset kernel without and with gradients, and their ratio."""
    import torch

    from fem.flight.definition.vehicle import default_vehicle
    from fem.flight.search.onset import onset_mach

    torch.set_num_threads(1)
    vehicle, params = default_vehicle(), perturbed(63)
    onset_mach(vehicle, params.take([0]), gradient=True)  # warm up
    plain = with_gradient = np.inf
    for _ in range(rounds):
        start = time.perf_counter()
        onset_mach(vehicle, params)
        plain = min(plain, time.perf_counter() - start)
        start = time.perf_counter()
        onset_mach(vehicle, params, gradient=True)
        with_gradient = min(with_gradient, time.perf_counter() - start)
    return plain, with_gradient, with_gradient / plain


def test_functions(seed: int = 11) -> tuple[list[dict], dict]:
    """``auto`` on each test function, and FORM's calls with forward differences."""
    from tests.uq.reliability_problems import PROBLEMS, limit_state, references
    from uq.failure_probability import estimate
    from uq.form import form

    refs, rows = references(), []
    for name in PROBLEMS:
        start = time.perf_counter()
        est = estimate(limit_state(name), method="auto", budget=4000, seed=seed)
        ref = refs[name]["p"]
        rows.append({"problem": name, "dimension": refs[name]["dimension"], "reference": ref,
                     "reference_samples": refs[name]["samples"], "auto": est.p_failure,
                     "ci": list(est.ci), "calls": est.calls,
                     "design_points": len(est.details["design_points"]),
                     "used": est.details["used"],
                     "covered": bool(est.ci[0] <= ref <= est.ci[1]),
                     "ratio": est.p_failure / ref, "seconds": time.perf_counter() - start})
    calls = {}
    for name in ("RSSpeedReducerShaft", "RSDampedOscillator"):
        g = limit_state(name)
        f = form(g)
        calls[name] = {"calls": f.calls, "beta": f.beta}
    return rows, calls


AUTO_BUDGET = 4000  # lvstab reliability's default for auto


def _auto_row(result, budget: int, seconds: float, reference: float) -> dict:
    e = result.estimate
    return {"budget": budget, "p": e.p_failure, "ci": list(e.ci), "cov": e.cov,
            "width": e.ci[1] - e.ci[0], "fe": result.n_fe, "seconds": seconds,
            "stopped_by": e.details.get("stopped_by"),
            "inside_reference": bool(e.ci[0] <= reference <= e.ci[1])}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--reference", type=int, default=3000, help="FE onsets of the reference")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()

    from distributed import Client

    from uq.simulation import importance_sampling
    from workflows.campaigns.cluster import local_cluster
    from workflows.campaigns.config import default_campaign
    from workflows.campaigns.seeds import generator
    from workflows.studies.limit_states import FiniteElementOnsets, fe_limit_state
    from workflows.studies.rare_events import reliability

    functions, form_calls = test_functions()
    t_plain, t_gradient, ratio = gradient_cost()
    config = default_campaign()
    with local_cluster(args.workers) as cluster, Client(cluster) as client:
        start = time.perf_counter()
        sorm_result = reliability(config, "sorm", client, m_req=M_REQ)  # FORM, then SORM
        t_sorm = time.perf_counter() - start
        form_estimate, sorm_estimate = sorm_result.form, sorm_result.estimate
        start = time.perf_counter()
        is_result = reliability(config, "is", client, m_req=M_REQ, budget=2000)
        t_is = time.perf_counter() - start
        start = time.perf_counter()
        subset_result = reliability(config, "subset", client, m_req=M_REQ, budget=4000)
        t_subset = time.perf_counter() - start
        onsets = FiniteElementOnsets(config, client)
        g = fe_limit_state(onsets, M_REQ)
        start = time.perf_counter()
        reference = importance_sampling(g, form_estimate.design_point, budget=args.reference,
                                        cov_target=0.0, batch=500,
                                        seed=generator(config.design.seed, "rare/reference"))
        t_reference = time.perf_counter() - start
        start = time.perf_counter()
        auto_result = reliability(config, "auto", client, m_req=M_REQ)
        t_auto = time.perf_counter() - start
        start = time.perf_counter()  # five times the budget: the interval narrows
        auto_large = reliability(config, "auto", client, m_req=M_REQ, budget=5 * AUTO_BUDGET)
        t_auto_large = time.perf_counter() - start
        two = two_region.run(client)

    ref_p, (ref_lo, ref_hi) = reference.p_failure, reference.ci
    is_e, sub_e = is_result.estimate, subset_result.estimate
    curvatures = sorm_estimate.details["curvatures"]
    result = {
        "m_req": M_REQ,
        "form_fe_calls": form_estimate.calls, "form_p": form_estimate.p_failure,
        "beta": form_estimate.beta, "sorm_p": sorm_estimate.p_failure,
        "sorm_fe_calls": sorm_result.n_fe,
        "curvatures": curvatures, "max_abs_curvature": float(np.max(np.abs(curvatures))),
        "design_point": sorm_result.design_point, "importance": sorm_result.importance,
        "is_p": is_e.p_failure, "is_cov": is_e.cov, "is_ci": list(is_e.ci),
        "fe_calls": is_result.n_fe, "subset_p": sub_e.p_failure, "subset_cov": sub_e.cov,
        "subset_fe_calls": subset_result.n_fe, "subset_ci": list(sub_e.ci),
        "reference_p": ref_p, "reference_ci": [ref_lo, ref_hi], "reference_cov": reference.cov,
        "reference_fe_calls": reference.calls,
        "is_inside_reference": bool(ref_lo <= is_e.p_failure <= ref_hi),
        "subset_inside_reference": bool(ref_lo <= sub_e.p_failure <= ref_hi),
        "form_ratio": form_estimate.p_failure / ref_p,
        "sorm_ratio": sorm_estimate.p_failure / ref_p,
        "gradient_cost_ratio": ratio, "onset_seconds": t_plain,
        "onset_with_gradient_seconds": t_gradient,
        "seconds": {"form_and_sorm": t_sorm, "is": t_is, "subset": t_subset,
                    "reference": t_reference, "auto": t_auto},
        "auto_p": auto_result.estimate.p_failure, "auto_ci": list(auto_result.estimate.ci),
        "auto_fe_calls": auto_result.n_fe,
        "auto_design_points": len(auto_result.estimate.details["design_points"]),
        "auto_used": auto_result.estimate.details["used"],
        "auto_inside_reference": bool(auto_result.estimate.ci[0] <= ref_p
                                      <= auto_result.estimate.ci[1]),
        "auto_budgets": [_auto_row(r, b, t, ref_p) for r, b, t in (
            (auto_result, AUTO_BUDGET, t_auto), (auto_large, 5 * AUTO_BUDGET, t_auto_large))],
        "test_functions": functions, "form_test_function_calls": form_calls,
        "two_region": two,
    }
    if args.json:
        print(json.dumps(result))
        return
    rows = [
        ("FORM: FE onsets (with gradients)", f"{result['form_fe_calls']}", "<= 50"),
        ("FORM: beta, P_f", f"{result['beta']:.4f}, {result['form_p']:.3e}", ""),
        ("SORM (Breitung): P_f", f"{result['sorm_p']:.3e}", ""),
        ("main curvatures at the design point", ", ".join(f"{k:+.4f}" for k in curvatures),
         ""),
        ("importance sampling: P_f, CoV, FE onsets",
         f"{is_e.p_failure:.3e}, {is_e.cov:.3f}, {is_result.n_fe}", "CoV <= 0.10, <= 2000"),
        ("subset simulation: P_f, CoV, FE onsets",
         f"{sub_e.p_failure:.3e}, {sub_e.cov:.3f}, {subset_result.n_fe}", ""),
        (f"reference: IS with {reference.calls} FE onsets",
         f"{ref_p:.3e} [{ref_lo:.3e}, {ref_hi:.3e}]", ""),
        ("FORM / reference, SORM / reference",
         f"{result['form_ratio']:.3f}, {result['sorm_ratio']:.3f}", "0.5 .. 2"),
        ("onset with gradients / onset alone", f"{ratio:.3f}", "<= 1.5"),
        ("auto: P_f [95 %], FE onsets",
         f"{result['auto_p']:.3e} [{result['auto_ci'][0]:.2e}, {result['auto_ci'][1]:.2e}], "
         f"{result['auto_fe_calls']}", "holds the reference"),
        *((f"auto, budget {r['budget']}: P_f [95 %], CoV, FE onsets",
           f"{r['p']:.3e} [{r['ci'][0]:.2e}, {r['ci'][1]:.2e}], {r['cov']:.3f}, {r['fe']}",
           "holds the reference") for r in result["auto_budgets"]),
        ("auto: interval width at 5x the budget / at the budget",
         f"{result['auto_budgets'][1]['width'] / result['auto_budgets'][0]['width']:.3f}",
         "<= 0.6"),
    ]
    print(f"default campaign, m_req = {M_REQ}, {args.workers} workers, FE model only")
    print(f"{'measure':<46} {'result':>36}  target")
    for name, value, target in rows:
        print(f"{name:<46} {value:>36}  {target}")
    print(f"\n{'test function':<22} {'d':>2} {'reference':>10} {'auto':>10} "
          f"{'95 % interval':>23} {'calls':>6} {'points':>6} {'by':>13}  covered")
    for r in functions:
        print(f"{r['problem']:<22} {r['dimension']:>2} {r['reference']:>10.3e} "
              f"{r['auto']:>10.3e} [{r['ci'][0]:.3e}, {r['ci'][1]:.3e}] {r['calls']:>6} "
              f"{r['design_points']:>6} {r['used']:>13}  {'yes' if r['covered'] else 'NO'}")
    for name, c in form_calls.items():
        print(f"FORM with forward differences on {name}: {c['calls']} calls (target <= 150)")
    print(f"\ntwo-region FE case ({two_region.CAMPAIGN.name}, m_req = {two['m_req']})")
    for name, value in two_region.rows(two):
        print(f"{name:<52} {value}")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
