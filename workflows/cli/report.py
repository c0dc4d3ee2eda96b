"""The reliability report and the main job: ``report``, ``demo`` (docs/report.md)."""

import argparse
import sys

from workflows.cli.options import (
    MAX_SURROGATE_SAMPLES,
    bounded,
    cluster_kwargs,
    cluster_options,
    json_option,
    print_json,
)


def register(sub) -> None:
    p = sub.add_parser("report", help="reliability report: DIR/report/index.html")
    p.add_argument("dir", help="campaign directory")
    p.add_argument("--samples", type=bounded(1000, MAX_SURROGATE_SAMPLES), default=10**6,
                   help="surrogate samples")
    p.add_argument("--verify", type=bounded(1, 10_000), default=256,
                   help="FE runs in the uncertain band")
    p.add_argument("--no-rare-events", dest="rare", action="store_false",
                   help="leave out FORM, SORM and importance sampling on the FE model")
    cluster_options(p)
    p.set_defaults(func=report)

    p = sub.add_parser("demo", help="the main job on the built-in defaults")
    p.add_argument("--out", default="runs/default", metavar="DIR")
    p.add_argument("--samples", type=bounded(8, 10**6), help="scale the default 512 samples")
    p.add_argument("--workers", type=int, default=2)  # checked against the CPUs
    json_option(p)
    p.set_defaults(func=demo)


def report(args: argparse.Namespace) -> None:
    from workflows.campaigns.cluster import dask_client
    from workflows.reports.campaign_report import build

    with dask_client(**cluster_kwargs(args)) as client:
        page = build(args.dir, client, n_surrogate=args.samples, max_verify=args.verify,
                     rare=args.rare)
    print(f"report: {page}")


def demo(args: argparse.Namespace) -> None:
    """Progress on standard error, the headline (or the JSON) on standard output."""
    from workflows.reports.demo import run_demo

    result = run_demo(args.out, samples=args.samples, workers=args.workers,
                      log=lambda line: print(line, file=sys.stderr, flush=True))
    if args.json:
        print_json(result.as_dict())
    else:
        print("\n".join(result.headline()))
