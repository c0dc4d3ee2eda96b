"""Design under uncertainty: ``lvstab design STUDY.yaml --out DIR`` (docs/design.md)."""

import argparse

from workflows.cli.options import (
    bounded,
    cluster_kwargs,
    cluster_options,
    json_option,
    print_json,
)


def register(sub) -> None:
    p = sub.add_parser("design", help="the loop design that meets its requirements with the "
                                      "highest probability (docs/design.md)")
    p.add_argument("study", metavar="STUDY.yaml",
                   help="a campaign file with a study block (docs/design.md)")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="the study's directory: its trials (study.db, resumed when run "
                        "again), result.json, design.yaml")
    p.add_argument("--trials", type=bounded(1, 100_000), metavar="N",
                   help="trials in all (default: the study block's)")
    p.add_argument("--no-report", action="store_true",
                   help="the study's result.json and design.yaml only, no report page")
    p.add_argument("--dask", action="store_true",
                   help="the trials on a dask cluster (local --workers, or --scheduler): "
                        "each worker freezes the plants once and draws trials from the "
                        "study's storage; without it, the study block's jobs threads here")
    cluster_options(p)
    json_option(p)
    p.set_defaults(func=design)


def design(args: argparse.Namespace) -> int:
    from workflows.studies.design import load_study
    from workflows.studies.design_run import check_out, prepare, record_study, run_study

    study = load_study(args.study)  # bad input: one line, exit 2, nothing written
    check_out(args.out, args.study)
    on_dask = args.dask or args.scheduler is not None or args.scheduler_file is not None
    if on_dask:
        from workflows.campaigns.cluster import check_cluster

        check_cluster(**cluster_kwargs(args))
    prepared = prepare(study)  # the requirements checked on the plant: still nothing written
    record_study(args.out, args.study)
    if not on_dask:
        result = run_study(study, args.out, trials=args.trials, prepared=prepared)
    else:
        from workflows.campaigns.cluster import dask_client

        with dask_client(**cluster_kwargs(args)) as client:
            result = run_study(study, args.out, trials=args.trials, prepared=prepared,
                               client=client)
    if not args.no_report:
        from workflows.reports.design_report import build_design

        result["report"] = str(build_design(args.out, result, study.vehicle))
    if args.json:
        print_json(result)
        return 0
    print(format_design(result))
    return 0


def format_design(r: dict) -> str:
    """The result as the text the command prints."""
    def row(name: str, d: dict) -> str:
        s, f = d["scoring"], d["fresh"]
        return (f"  {name:<6} P(every requirement met) {s['p_pass']:.4f} on the "
                f"{s['n']} scoring samples; {f['p_pass']:.4f} [{f['ci'][0]:.4f}, "
                f"{f['ci'][1]:.4f}] on {f['n']} fresh ones")
    lines = [f"{r['vehicle']}: {r['trials']} designs ({r['objective']}) on {r['samples']} "
             f"samples x {r['flight_states']} flight states",
             row("start", r["start"]), row("best", r["best"]),
             f"  the optimiser's estimate overstated the best by {r['overstated_by']:+.4f}"]
    for path, v in r["variables"].items():
        start = "none" if v["start"] is None else f"{v['start']:.4g}"
        lines.append(f"  {path:<32} {start:>10} -> {v['best']:.4g}  "
                     f"(bounds {v['low']:g}..{v['high']:g})")
    if r["filters"] is not None:
        lines.append(f"  filters added: {r['filters']}")
    worst = [(k, v) for k, v in sorted(r["best"]["fresh"]["events"].items(),
                                       key=lambda kv: -kv[1])[:3] if v > 0]
    lines.append("  what still fails (fresh samples): " + ", ".join(f"{k} {v:.4f}" for k, v in
                                                                   worst) if worst else
                 "  nothing fails on the fresh samples")
    lines.append(f"  the designed vehicle: {r['design_file']}")
    if "report" in r:
        lines.append(f"  the report: {r['report']}")
    return "\n".join(lines)
