"""Flight-control benchmark, one run (docs/control.md).

1. One sample of ``default-controlled`` (reduced model, 16 modes, one thread): its
   closed-loop onset plus its margins at ``--states`` flight states (default 60),
   against its open-loop onset, taking turns, best of ``--repeats``:
   ``closed_loop_ratio`` (target <= 3).
2. A data-book vehicle of three modes (CR-826's Appendix A, the gyro at SN400 and case
   D's loop) at ``--book-points`` flight points (default 50, between its 0.5 and 152 s):
   its margins, best of ``--repeats`` (target: under 1 s).
3. The margins of ``--samples`` samples (default 512; stiffness, gyro station and
   actuator bandwidth drawn as in the README's campaign) as a campaign on 2 local
   dask workers: wall time, and the peak resident memory of the submitting process and
   of each worker (target: each under 2 GB).

Usage: python benchmarks/control.py [--json] [--samples N] [--states N] [--book-points N]
       [--repeats N]
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import argparse
import json
import resource
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parents[1]))

import torch

torch.set_num_threads(1)


def one_sample(states: int, repeats: int) -> dict:
    from fem.flight.ascent.parameters import Parameters
    from fem.flight.definition.vehicle import load_vehicle
    from fem.flight.loop.trajectory_margins import trajectory_margins
    from fem.flight.search.onset import onset_mach
    from fem.flight.search.solver import Solver
    from fem.flight.studies.margin_studies import mach_grid

    v = load_vehicle("default-controlled")
    p = Parameters().resolved(v.chamber_pressure).take([0])

    def closed() -> None:
        solver = Solver(v, "reduced", loop=True)
        onset_mach(v, p, loop=True)
        trajectory_margins(solver, p, mach_grid(v, p, 0.05, 2.8, states))

    def open_() -> None:
        onset_mach(v, p, loop=False)

    best = {"closed": float("inf"), "open": float("inf")}
    closed(), open_()  # warm: imports, caches
    for _ in range(repeats):
        for name, run in (("closed", closed), ("open", open_)):
            start = time.perf_counter()
            run()
            best[name] = min(best[name], time.perf_counter() - start)
    return {"closed_s": best["closed"], "open_s": best["open"],
            "closed_loop_ratio": best["closed"] / best["open"], "states": states}


def data_book(points: int, repeats: int) -> dict:
    from fem.flight.databook.cr826 import example
    from fem.flight.databook.studies import book_margins

    book = example("appendix")
    book = type(book)(book.spec.model_copy(update={"control": book.spec.control.model_copy(
        update={"attitude_sensor": "SN400", "rate_gyro": "SN400"})}))
    book_margins(book, points)  # warm
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        book_margins(book, points)
        best = min(best, time.perf_counter() - start)
    return {"points": points, "modes": book.n_modes, "margins_s": best}


def campaign(samples: int) -> dict:
    from distributed import Client

    from lvstab.schema import validate
    from workflows.campaigns.cluster import local_cluster
    from workflows.campaigns.config import CampaignConfig
    from workflows.campaigns.lifecycle import create, execute, summary

    config = validate(CampaignConfig, {
        "vehicle": "default-controlled",
        "parameters": {
            "stiffness_scale": {"dist": "normal", "mean": 1.0, "std": 0.05},
            "control/rate_gyro": {"dist": "normal", "mean": 14.0, "std": 1.0},
            "control/actuator/omega": {"dist": "normal", "mean": 50.0, "std": 5.0}},
        "design": {"method": "lhs", "samples": samples, "seed": 2026}})
    with tempfile.TemporaryDirectory() as tmp, local_cluster(2) as cluster, \
            Client(cluster) as client:
        start = time.perf_counter()
        execute(create(config, Path(tmp) / "c"), client, progress=False)
        wall = time.perf_counter() - start
        workers = client.run(lambda: resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
        p_any = summary(Path(tmp) / "c").control["events"]["any"]["p"]
    own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return {"samples": samples, "wall_s": wall, "samples_per_s": samples / wall,
            "submitter_peak_gb": own / 2**20,
            "worker_peak_gb": [kb / 2**20 for kb in workers.values()], "p_any": p_any}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--samples", type=int, default=512)
    parser.add_argument("--states", type=int, default=60)
    parser.add_argument("--book-points", type=int, default=50)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    one = one_sample(args.states, args.repeats)
    book = data_book(args.book_points, args.repeats)
    many = campaign(args.samples)
    result = {"one_sample": one, "data_book": book, "campaign": many,
              "targets": {"closed_loop_ratio": 3.0, "peak_gb": 2.0, "data_book_s": 1.0}}
    if args.json:
        print(json.dumps(result))
        return
    print(f"{'quantity':<52} {'value':>10}  target")
    print(f"{'open-loop onset, one sample (s)':<52} {one['open_s']:>10.3f}")
    print(f"{'closed-loop onset + margins at ' + str(one['states']) + ' states (s)':<52} "
          f"{one['closed_s']:>10.3f}")
    print(f"{'closed_loop_ratio':<52} {one['closed_loop_ratio']:>10.2f}  <= 3")
    label = f"data book, {book['modes']} modes: margins at {book['points']} points (s)"
    print(f"{label:<52} {book['margins_s']:>10.3f}  < 1")
    print(f"{'campaign of ' + str(many['samples']) + ' samples, 2 workers (s)':<52} "
          f"{many['wall_s']:>10.1f}")
    print(f"{'  samples per second':<52} {many['samples_per_s']:>10.1f}  >= 20")
    print(f"{'submitting process peak (GB)':<52} {many['submitter_peak_gb']:>10.2f}  < 2")
    for i, gb in enumerate(many["worker_peak_gb"]):
        print(f"{'worker ' + str(i) + ' peak (GB)':<52} {gb:>10.2f}  < 2")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
