"""Campaign throughput benchmark (issue 4 targets), one run.

A 256-sample default campaign on a local dask cluster with 1 and with 2 worker
processes (one thread each), against the bare batched kernel in this process
evaluating the same chunks one after another. The clock starts once the workers
have imported the task's modules (reported separately: a one-off per worker).

Targets: >= 1.7x with 2 workers; samples per second per core within 20 % of the
bare kernel (the scheduling overhead). Each rate is the best of ``--rounds`` runs, the
three configurations taking turns, so that the shared machine's load bursts fall on
all of them alike.
Usage: python benchmarks/campaign.py [--json] [--samples N] [--rounds R]
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from workflows.campaigns.cluster import local_cluster, warm_up
from workflows.campaigns.config import default_campaign, with_overrides
from workflows.campaigns.evaluate import evaluate_chunk
from workflows.campaigns.lifecycle import create, draw_samples, execute

torch.set_num_threads(1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--samples", type=int, default=256)
    parser.add_argument("--rounds", type=int, default=3, help="best of this many runs of each")
    args = parser.parse_args()
    from distributed import Client

    config = with_overrides(default_campaign(), samples=args.samples)
    samples = draw_samples(config)
    chunk = config.solver.chunk
    times = {"bare": np.inf, 1: np.inf, 2: np.inf}
    warm = {}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.rounds):  # the three take turns: a load burst falls on all
            campaign = create(config, Path(tmp) / f"bare{r}")
            start = time.perf_counter()
            for i in range(campaign.manifest["n_chunks"]):
                evaluate_chunk(campaign.vehicle, config.task_settings()[0],
                               config.mach.model_dump(),
                               samples.iloc[i * chunk : (i + 1) * chunk].reset_index(drop=True))
            times["bare"] = min(times["bare"], time.perf_counter() - start)
            for workers in (1, 2):
                with local_cluster(workers) as cluster, Client(cluster) as client:
                    warm[workers] = warm_up(client)  # imports: once per worker, not timed
                    start = time.perf_counter()
                    execute(create(config, Path(tmp) / f"w{workers}-{r}"), client,
                            progress=False)
                    times[workers] = min(times[workers], time.perf_counter() - start)
    t_bare = times.pop("bare")
    per_core = {w: args.samples / t / w for w, t in times.items()}
    bare = args.samples / t_bare
    result = {"speedup_2_workers": times[1] / times[2],
              "overhead": 1 - per_core[2] / bare,
              "samples_per_second": {"bare": bare, "1_worker": args.samples / times[1],
                                     "2_workers": args.samples / times[2]},
              "samples": args.samples, "chunk": chunk, "rounds": args.rounds,
              "worker_warm_up_seconds": warm}
    if args.json:
        print(json.dumps(result))
        return
    print(f"{args.samples}-sample default campaign, chunks of {chunk}")
    print(f"{'measure':<46} {'result':>12}  target")
    print(f"{'bare kernel, samples/s (one core)':<46} {bare:>12.2f}")
    print(f"{'1 worker, samples/s':<46} {args.samples / times[1]:>12.2f}")
    print(f"{'2 workers, samples/s':<46} {args.samples / times[2]:>12.2f}")
    print(f"{'speed-up with 2 workers':<46} {result['speedup_2_workers']:>11.2f}x  >= 1.7x")
    print(f"{'per-core shortfall vs bare kernel (2 workers)':<46} "
          f"{100 * result['overhead']:>11.1f}%  <= 20 %")
    print(f"{'worker start-up (imports), not in the rates':<46} {warm[2]:>11.2f}s")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
