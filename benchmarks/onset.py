"""Onset kernel benchmark, one thread, one run.

The batched kernel (`fem.flight.search.onset.onset_mach`: a march on a grid no coarser than 0.01
Mach in the stationary modal basis with the near-axis truncation correction, batched
bisection) against a plain baseline with the same definition on a dense grid
(`tests.oracle.loop_onset`: loop assembly, full model, SciPy eigenvalues at every
point of a uniform 0.01 Mach grid from 0.05 to 2.8, an elastic branch unstable at the
start gives the start, else linear interpolation of sigma at the first crossing), on
the default vehicle and perturbed ones drawn from the default campaign's
distributions. The baseline is timed on a subset of the vehicles (it takes seconds
each) and its rate is per vehicle; the onset difference is over that subset.

Also timed, taking turns with the kernel: the same kernel on a 0.05 grid (the density
of the search before it was made to find narrow windows), to show what the robust
search costs; and the same vehicles each with its own structure (the second stage's
stiffness and the payload bay's mass as scaled normals of 8 % and 10 %, and a
lognormal stiffness field, std 0.05, exponential, 20 m: nine Karhunen-Loeve terms),
which gives every sample its own modal basis and parts.

Also counted: the flight states whose eigenvalues an onset takes (``eigen_solves_per_onset``).

Targets: speedup >= 100, onsets within 0.003 Mach; issue 39's >= 100 onsets per second per
core (>= 50 with every sample its own structure), on the machine of the issue; absolute
rates vary with the machine.
Usage: python benchmarks/onset.py [--json] [--vehicles N] [--baseline N]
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

sys.path.insert(0, str(Path(__file__).parents[1]))  # the loop oracle lives in tests/

import numpy as np
import torch

from fem.flight.ascent.parameters import Parameters
from fem.flight.definition.vehicle import default_vehicle
from fem.flight.search.onset import onset_mach
from tests.oracle import loop_onset

torch.set_num_threads(1)


def perturbed(n: int, seed: int = 2026) -> Parameters:
    """The default vehicle first, then ``n`` draws of the default campaign's normals."""
    rng = np.random.default_rng(seed)
    def draw(mean, std):
        return np.concatenate([[mean], rng.normal(mean, std, n)])
    return Parameters(stiffness_scale=draw(1.0, 0.05), normal_force_scale=draw(1.0, 0.10),
                      nose_drag_scale=draw(1.0, 0.10), friction_scale=draw(1.0, 0.10),
                      chamber_pressure=draw(7.0e6, 0.245e6))


def with_own_structure(vehicle, params: Parameters, seed: int = 7) -> Parameters:
    """``params`` on vehicles of their own: two segment paths and a stiffness field."""
    from fem.flight.ascent.variants import Variants
    from uq.fields import karhunen_loeve

    rng = np.random.default_rng(seed)
    n = params.size
    stage, payload = "segments/stage 2/E_over_rho", "segments/payload bay/mass_per_length"
    kl = karhunen_loeve(vehicle.element_centres, vehicle.mesh.lengths, std=0.05,
                        correlation_length=20.0)
    log = kl.field(rng.standard_normal((n, kl.terms)))
    return Parameters(**params.as_dict(), variants=Variants(
        {stage: rng.normal(1, 0.08, n), payload: rng.normal(1, 0.1, n)},
        frozenset({stage, payload}), log))


def solves_per_onset(vehicle, params: Parameters) -> float:
    """The flight states whose eigenvalues the kernel computes per onset (march,
    tracking refinements, bisection), counted at the solver."""
    from fem.flight import solver

    states = []
    original = solver.Solver.__call__

    def counted(self, p, trajectory, rows, mach, chunk=2048):
        states.append(len(rows))
        return original(self, p, trajectory, rows, mach, chunk)

    solver.Solver.__call__ = counted
    try:
        onset_mach(vehicle, params)
    finally:
        solver.Solver.__call__ = original
    return sum(states) / params.size


def timed(func, rounds: int = 3) -> tuple[object, float]:
    best, out = np.inf, None
    for _ in range(rounds):
        start = time.perf_counter()
        out = func()
        best = min(best, time.perf_counter() - start)
    return out, best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--vehicles", type=int, default=64, help="perturbed vehicles")
    parser.add_argument("--baseline", type=int, default=4, help="vehicles for the baseline")
    args = parser.parse_args()
    vehicle = default_vehicle()
    params = perturbed(args.vehicles)
    n = params.size
    onset_mach(vehicle, params.take([0]))  # warm up (imports, caches)

    own = with_own_structure(vehicle, params)
    t_fast = t_coarse = t_own = np.inf
    for _ in range(3):  # the kernels take turns, best of three each
        fast, t = timed(lambda: onset_mach(vehicle, params), rounds=1)
        t_fast = min(t_fast, t)
        _, t = timed(lambda: onset_mach(vehicle, params, w_min=0.05), rounds=1)
        t_coarse = min(t_coarse, t)
        owned, t = timed(lambda: onset_mach(vehicle, own), rounds=1)
        t_own = min(t_own, t)

    grid = np.round(np.arange(0.05, 2.8 + 1e-9, 0.01), 10)
    picks = np.linspace(0, n - 1, args.baseline).round().astype(int)
    start = time.perf_counter()
    slow = [loop_onset(vehicle, params.take([i]), grid) for i in picks]
    t_slow = time.perf_counter() - start

    rate_fast, rate_slow = n / t_fast, len(picks) / t_slow
    solves = solves_per_onset(vehicle, params)
    diff = max(abs(fast.mach[i] - s["mach"]) for i, s in zip(picks, slow, strict=True))
    same = all(fast.type[i] == s["type"] and bool(fast.at_start[i]) == s["at_start"]
               for i, s in zip(picks, slow, strict=True))
    result = {"speedup": rate_fast / rate_slow, "max_onset_difference": float(diff),
              "onsets_per_second": rate_fast, "ms_per_onset": 1e3 / rate_fast,
              "eigen_solves_per_onset": solves, "baseline_per_second": rate_slow,
              "coarse_grid_per_second": n / t_coarse,
              "robust_search_cost": t_fast / t_coarse,
              "own_structure_per_second": n / t_own, "own_structure_cost": t_own / t_fast,
              "own_structure_failed": int(np.sum(owned.status != "ok")),
              "vehicles": n, "baseline_vehicles": len(picks), "types_agree": same,
              "default_onset": float(fast.mach[0]),
              "onset_range": [float(fast.mach.min()), float(fast.mach.max())]}
    if args.json:
        print(json.dumps(result))
        return
    print(f"default vehicle and {args.vehicles} perturbed ones, one thread")
    print(f"{'measure':<52} {'result':>14}  target")
    print(f"{'kernel (0.01 grid), onsets per second, one core':<52} {rate_fast:>14.2f}  >= 100")
    print(f"{'  eigen-solutions (flight states) per onset':<52} {solves:>14.1f}")
    print(f"{'kernel on a 0.05 grid, onsets per second':<52} {n / t_coarse:>14.2f}")
    print(f"{'kernel, each vehicle its own structure, per second':<52} {n / t_own:>14.2f}  >= 50")
    print(f"{'  its cost against the shared structure':<52} {t_own / t_fast:>13.2f}x")
    print(f"{'plain baseline (0.01 grid), onsets per second':<52} {rate_slow:>14.3f}")
    print(f"{'speed-up over the baseline':<52} {result['speedup']:>13.0f}x  >= 100x")
    print(f"{'largest onset difference (Mach)':<52} {diff:>14.1e}  <= 0.003")
    print(f"{'default vehicle onset (Mach)':<52} {fast.mach[0]:>14.4f}")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
