"""Onset kernel benchmark (issue 3 target), one thread, one run.

The batched kernel (`fem.onset.onset_mach`: coarse tracked sweep in the stationary
modal basis, bisection with its truncation correction) against the plain baseline
(`fem.reference.loop_onset`: loop assembly, full model, SciPy eigenvalues on a
uniform 0.01 Mach grid from 0.05 to 2.8, linear interpolation of sigma), on the
default vehicle and perturbed ones drawn from the default campaign's distributions.
The baseline is timed on a subset of the vehicles (it takes seconds each) and its
rate is per vehicle; the onset difference is over that subset.

Target: >= 100x more onset evaluations per second per core, onsets within 0.003 Mach.
Usage: python benchmarks/onset.py [--json] [--vehicles N] [--baseline N]
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import argparse
import json
import time

import numpy as np
import torch

from fem.onset import onset_mach
from fem.parameters import Parameters
from fem.reference import loop_onset
from fem.vehicle import default_vehicle

torch.set_num_threads(1)


def perturbed(n: int, seed: int = 2026) -> Parameters:
    """The default vehicle first, then ``n`` draws of the default campaign's normals."""
    rng = np.random.default_rng(seed)
    def draw(mean, std):
        return np.concatenate([[mean], rng.normal(mean, std, n)])
    return Parameters(stiffness_scale=draw(1.0, 0.05), normal_force_scale=draw(1.0, 0.10),
                      nose_drag_scale=draw(1.0, 0.10), friction_scale=draw(1.0, 0.10),
                      chamber_pressure=draw(7.0e6, 0.245e6))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--vehicles", type=int, default=64, help="perturbed vehicles")
    parser.add_argument("--baseline", type=int, default=4, help="vehicles for the baseline")
    args = parser.parse_args()
    vehicle = default_vehicle()
    params = perturbed(args.vehicles)
    n = params.size

    start = time.perf_counter()
    fast = onset_mach(vehicle, params)
    t_fast = time.perf_counter() - start

    grid = np.round(np.arange(0.05, 2.8 + 1e-9, 0.01), 10)
    picks = np.linspace(0, n - 1, args.baseline).round().astype(int)
    start = time.perf_counter()
    slow = [loop_onset(vehicle, params.take([i]), grid) for i in picks]
    t_slow = time.perf_counter() - start

    rate_fast, rate_slow = n / t_fast, len(picks) / t_slow
    diff = max(abs(fast.mach[i] - s["mach"]) for i, s in zip(picks, slow, strict=True))
    same_type = all(fast.type[i] == s["type"] for i, s in zip(picks, slow, strict=True))
    result = {"speedup": rate_fast / rate_slow, "max_onset_difference": float(diff),
              "kernel_per_second": rate_fast, "baseline_per_second": rate_slow,
              "vehicles": n, "baseline_vehicles": len(picks), "types_agree": same_type,
              "default_onset": float(fast.mach[0]),
              "onset_range": [float(fast.mach.min()), float(fast.mach.max())]}
    if args.json:
        print(json.dumps(result))
        return
    print(f"default vehicle and {args.vehicles} perturbed ones, one thread")
    print(f"{'measure':<44} {'result':>14}  target")
    print(f"{'batched kernel, onsets per second':<44} {rate_fast:>14.2f}")
    print(f"{'plain baseline, onsets per second':<44} {rate_slow:>14.3f}")
    print(f"{'speed-up':<44} {result['speedup']:>13.0f}x  >= 100x")
    print(f"{'largest onset difference (Mach)':<44} {diff:>14.1e}  <= 0.003")
    print(f"{'default vehicle onset (Mach)':<44} {fast.mach[0]:>14.4f}")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
