"""Design-study benchmark, one run (docs/design.md): ``--designs`` loop designs (default
100) scored on ``--samples`` samples (default 256; stiffness, gyro station and actuator
bandwidth drawn as in docs/control.md's campaign) at ``--states`` flight states each
(default 30) of ``default-controlled``: the plant frozen once, then every design's
margins and closed loop on it (:class:`fem.flight.studies.loop_design.FrozenPlant`),
one design at a time and two at once (two threads; PyTorch and BLAS on one thread
each). Target: the whole study (the freeze and every design) within 5 minutes on 2
cores. The designs: the schedule's ``design/factor`` and ``design/zeta_c`` and the
actuator's bandwidth on a scrambled Halton sequence over the bounds of
docs/design.md's example.

Usage: python benchmarks/design.py [--json] [--designs N] [--samples N] [--states N]
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import argparse
import json
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parents[1]))

import numpy as np
import torch

torch.set_num_threads(1)


def main() -> dict:
    from scipy.stats import qmc

    from fem.flight.ascent.parameters import Parameters
    from fem.flight.ascent.variants import Variants
    from fem.flight.definition.vehicle import load_vehicle
    from fem.flight.studies.loop_design import FrozenPlant

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--designs", type=int, default=100)
    parser.add_argument("--samples", type=int, default=256)
    parser.add_argument("--states", type=int, default=30)
    args = parser.parse_args()
    v = load_vehicle("default-controlled")
    rng = np.random.default_rng(2026)
    n = args.samples
    p = Parameters(stiffness_scale=rng.normal(1.0, 0.05, n), variants=Variants(values={
        "control/rate_gyro": rng.normal(14.0, 1.0, n)}))
    start = time.perf_counter()
    plant = FrozenPlant.of_vehicle(v, p, points=args.states)
    freeze = time.perf_counter() - start
    unit = qmc.Halton(3, seed=1).random(args.designs)
    low, high = np.array([0.8, 0.5, 30.0]), np.array([2.0, 0.95, 80.0])
    designs = [{"control/design/factor": a, "control/design/zeta_c": b,
                "control/actuator/omega": c} for a, b, c in low + unit * (high - low)]

    def passing(values: dict) -> float:
        w = plant.margins(values).worst()
        return float(np.mean(w["rigid_phase_margin_deg"] >= 30))

    start = time.perf_counter()
    one = [passing(d) for d in designs[: max(1, args.designs // 10)]]
    per_design = (time.perf_counter() - start) / len(one)
    start = time.perf_counter()
    with ThreadPoolExecutor(2) as pool:
        both = list(pool.map(passing, designs))
    two = time.perf_counter() - start
    assert np.allclose(one, both[: len(one)])  # the same scores whatever the threads
    result = {"samples": n, "states": args.states, "designs": args.designs,
              "freeze_seconds": freeze, "seconds_per_design_one_thread": per_design,
              "designs_seconds_two_threads": two, "study_seconds": freeze + two,
              "target_seconds": 300.0, "met": freeze + two <= 300.0}
    rows = [("freeze the plant", f"{freeze:.1f} s"),
            ("one design, one thread", f"{per_design:.2f} s"),
            (f"{args.designs} designs, two at once", f"{two:.1f} s"),
            ("the study (freeze + designs)", f"{freeze + two:.1f} s (target 300 s)")]
    if not args.json:
        print(f"{n} samples x {args.states} flight states, default-controlled")
        for name, value in rows:
            print(f"  {name:<34} {value}")
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
