"""The vehicle in time, one run (docs/performance.md, "The vehicle in time"): the
controlled default vehicle flown from lift-off to burnout after a 1 degree attitude
error (one sample, one thread, best of three), 512 samples of it in one batch (stiffness and gain
varied; two threads), and its time-domain gain and delay margins (one thread); each
against its target (1 s, 60 s on 2 cores, 15 s), with the steps and the samples' state.

Usage: python benchmarks/transient.py [--json] [--samples N]
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "2")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "2")
os.environ.setdefault("MKL_NUM_THREADS", "2")

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parents[1]))

import numpy as np
import torch

TARGETS = {"one_vehicle_s": 1.0, "batch_s": 60.0, "margins_s": 15.0}


def main() -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--samples", type=int, default=512)
    args = parser.parse_args()

    from fem.flight.ascent.parameters import Parameters
    from fem.flight.ascent.variants import Variants
    from fem.flight.definition.vehicle import load_vehicle
    from fem.flight.transient.simulate import Inputs, simulate
    from fem.flight.transient.time_margins import time_margins

    vehicle = load_vehicle("default-controlled")
    inputs = Inputs(attitude=np.radians(1.0), mode_amplitude=1e-4)
    torch.set_num_threads(1)
    simulate(vehicle, inputs=inputs, end=0.5)  # warm: imports, first kernels
    one_s = np.inf  # best of three: the machine is shared
    for _ in range(3):
        t0 = time.perf_counter()
        one = simulate(vehicle, inputs=inputs)
        one_s = min(one_s, time.perf_counter() - t0)
    rng = np.random.default_rng(0)
    n = args.samples
    params = Parameters(stiffness_scale=rng.normal(1.0, 0.05, n), variants=Variants(
        values={"control/gain_scale": rng.uniform(0.6, 3.0, n)},
        scaled=frozenset({"control/gain_scale"})))
    torch.set_num_threads(2)
    t0 = time.perf_counter()
    batch = simulate(vehicle, params, inputs=inputs)
    batch_s = time.perf_counter() - t0
    torch.set_num_threads(1)
    t0 = time.perf_counter()
    margins = time_margins(vehicle)
    margins_s = time.perf_counter() - t0
    rows = [
        {"case": "one vehicle, lift-off to burnout (1 thread)", "seconds": one_s,
         "target": TARGETS["one_vehicle_s"], "steps": int(one.t.size - 1)},
        {"case": f"{n} samples in one batch (2 threads)", "seconds": batch_s,
         "target": TARGETS["batch_s"], "steps": int(batch.t.size - 1)},
        {"case": "time-domain gain and delay margins (1 thread)", "seconds": margins_s,
         "target": TARGETS["margins_s"], "steps": None},
    ]
    result = {"rows": rows, "samples": n, "modes": 6,
              "state_size": int(batch.modes.shape[2]),
              "margins": {k: v.get("db", v["value"]) for k, v in margins.items()},
              "met": all(r["seconds"] <= r["target"] for r in rows)}
    if not args.json:
        print(f"{'case':<48} {'s':>8} {'target':>8} {'steps':>7}")
        for r in rows:
            steps = "" if r["steps"] is None else r["steps"]
            print(f"{r['case']:<48} {r['seconds']:>8.2f} {r['target']:>8.1f} {steps:>7}")
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
