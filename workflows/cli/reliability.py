"""Small failure probabilities: ``lvstab reliability [CONFIG | DIR] --method ...``
(docs/reliability.md)."""

import argparse
import sys
from pathlib import Path

from workflows.cli.options import (
    bounded,
    cluster_kwargs,
    cluster_options,
    json_option,
    number,
    print_json,
)

EXIT_NOT_CONVERGED = 1
METHODS = ("auto", "form", "sorm", "is", "subset", "mc")  # workflows.studies.rare_events.METHODS


def register(sub) -> None:
    p = sub.add_parser("reliability", help="FORM, SORM, importance sampling, subset "
                       "simulation or Monte Carlo on the FE model")
    p.add_argument("source", nargs="?", metavar="CONFIG | DIR",
                   help="campaign YAML or campaign directory (its surrogate assists, if "
                        "trained); default: the built-in campaign")
    p.add_argument("--method", default="auto", choices=METHODS,
                   help="auto (default: design points, a mixture over them, a subset "
                        "check; docs/reliability.md), form, sorm, is, subset, mc")
    p.add_argument("--m-req", type=float, metavar="M", help="default: the campaign's m_req")
    p.add_argument("--budget", type=bounded(1, 10**6), metavar="N",
                   help="FE onsets allowed (default auto 4000, form 50, sorm 100, is 2000, "
                        "subset 4000, mc 10000)")
    p.add_argument("--target-cov", type=float, metavar="C",
                   help="auto: stop sampling when the coefficient of variation reaches C "
                        "(0 < C < 1) instead of spending the whole budget")
    p.add_argument("--seed", type=int, metavar="S",
                   help="root seed of the random streams (default: the campaign's)")
    p.add_argument("--no-surrogate", action="store_true",
                   help="FE model only, even where DIR has a trained surrogate")
    p.add_argument("--target", metavar="NAME",
                   help="a controlled vehicle's margin instead of the onset, e.g. "
                        "rigid_phase_margin_deg (docs/control.md); with --limit")
    p.add_argument("--limit", type=float, metavar="VALUE",
                   help="the margin's requirement: failure where its worst value along the "
                        "trajectory is below it (the lower gain margin: above)")
    p.add_argument("--branches", type=bounded(1, 6), metavar="B",
                   help="also each of bending modes 1..B's own onset as a limit state: "
                        "FORM per branch and the system FORM estimate (auto: their "
                        "design points)")
    p.add_argument("--event", action="append", metavar="NAME=LIMIT",
                   help="a controlled vehicle's margin below its requirement as one more "
                        "way to fail (repeatable): the union with the onset below m_req, "
                        "FORM per event and the system's (docs/reliability.md)")
    p.add_argument("--out", metavar="FILE.json", help="also write the JSON result there")
    cluster_options(p)
    json_option(p)
    p.set_defaults(func=reliability)


def _source(args: argparse.Namespace):
    """The config, its base directory, the vehicle spec and the surrogate (or None)."""
    from workflows.campaigns.config import load_campaign

    source = Path(args.source) if args.source else None
    if source is not None and source.is_dir():
        from workflows.campaigns.directory import open_campaign

        campaign = open_campaign(source)
        model = None
        if not args.no_surrogate and (source / "surrogate" / "metadata.json").is_file():
            from surrogates.model import OnsetSurrogate

            model = OnsetSurrogate.load(source / "surrogate")
        return campaign.config, source, campaign.vehicle, model
    from workflows.campaigns.directory import resolve_vehicle

    config, base = load_campaign(args.source)
    vehicle = resolve_vehicle(config, base)
    return config.bound(vehicle), base, vehicle, None  # paths checked: exit 2 here


def reliability(args: argparse.Namespace) -> int:
    from lvstab.errors import InputError
    from uq.rare_events import NotConverged
    from workflows.campaigns.cluster import dask_client
    from workflows.studies.limit_states import check_options, parse_events
    from workflows.studies.rare_events import BUDGET, check_request
    from workflows.studies.rare_events import reliability as estimate

    config, base, vehicle, model = _source(args)
    m_req = config.m_req if args.m_req is None else args.m_req
    events = parse_events(args.event)
    check_options(vehicle, target=args.target, limit=args.limit, branches=args.branches or 0,
                  events=events)
    check_request(config, args.method, m_req, BUDGET[args.method] if args.budget is None
                  else args.budget, target=args.target,
                  events=bool(events))  # bad input: exit 2, no cluster
    if args.target_cov is not None and (args.method != "auto"
                                        or not 0 < args.target_cov < 1):
        raise InputError(f"--target-cov: expected 0 < C < 1 with --method auto, got "
                         f"{args.target_cov} with --method {args.method}")
    try:
        with dask_client(**cluster_kwargs(args)) as client:
            result = estimate(config, args.method, client, m_req=m_req, budget=args.budget,
                              seed=args.seed, surrogate=model, base=base, vehicle=vehicle,
                              target=args.target, limit=args.limit,
                              branches=args.branches or 0, events=events,
                              target_cov=args.target_cov)
    except NotConverged as exc:
        last = config.space.from_standard_normal(exc.last)[0]
        where = ", ".join(f"{n}={v:.6g}" for n, v in zip(config.space.names, last,
                                                          strict=True))
        print(f"lvstab: reliability: {exc}; last iterate: {where}", file=sys.stderr)
        if args.json:  # a program reading the JSON learns what was reached
            budget = BUDGET[args.method] if args.budget is None else args.budget
            print_json({"status": "not_converged", "method": args.method,
                        "message": str(exc), "m_req": m_req, "budget": budget,
                        **exc.details, "last_iterate": dict(zip(config.space.names, last,
                                                                strict=True))})
        return EXIT_NOT_CONVERGED
    data = {"status": "converged", **result.as_dict()}
    if args.out:
        from lvstab.storage import write_json

        write_json(args.out, data)
    if args.json:
        print_json(data)
        return 0
    print(format_result(data))
    return 0


def format_result(r: dict) -> str:
    """The result as the text the command prints."""
    def below(name: str, limit: float) -> str:
        return (f"onset < {limit:g}" if name == "onset_mach" else
                f"{name} {'>' if name.endswith('low_db') else '<'} {limit:g}")

    event = (" or ".join(below(e["event"], e["limit"]) for e in r["events"])
             if r.get("events") else below(r.get("target", "onset_mach"),
                                           r["m_req"] if r.get("limit") is None
                                           else r["limit"]))
    lines = [f"P({event}) by {r['method']}: {number(r['p_failure'], '.4e')}"
             + (f"  [{r['ci'][0]:.4e}, {r['ci'][1]:.4e}]" if r["ci"] else "")
             + (f"  CoV {r['cov']:.3f}" if r["cov"] is not None else ""),
             f"  reliability index beta {number(r['beta'], '.4f')}; FE onsets {r['n_fe']}"
             + (f", surrogate predictions {r['n_surrogate']}" if r["n_surrogate"] else "")]
    d = r["details"]
    if r["method"] == "auto":
        c = d["check"]
        betas = ", ".join(f"{p['beta']:.3f}" for p in d["design_points"])
        lines.append(f"  {len(d['design_points'])} design point(s) by {d['design_point_source']}"
                     f" (beta {betas}); "
                     f"the estimate by {d['used']}; the check: subset simulation "
                     f"{c['p_failure']:.3e} [{c['ci'][0]:.3e}, {c['ci'][1]:.3e}]")
    for key in ("warning", "note"):
        if key in d:
            lines.append(f"  {key}: {d[key]}")
    if r["design_point"]:
        lines.append(f"  {'design point':<20} {'value':>14} {'importance':>11}")
        for name, value in r["design_point"].items():
            lines.append(f"  {name:<20} {value:>14.6g} {r['importance'][name]:>11.4f}")
    for b in r.get("branches") or ():
        lines.append(f"  bending mode {b['mode']} alone: " + (
            f"FORM beta {b['beta']:.4f}, P {b['p_failure']:.4e}" if b["converged"] else
            "no FORM design point (its search did not converge within its budget)"))
    for e in r.get("events") or ():
        lines.append(f"  {below(e['event'], e['limit'])} alone: " + (
            f"FORM beta {e['beta']:.4f}, P {e['p_failure']:.4e}" if e["converged"] else
            "no FORM design point (its search did not converge within its budget)"))
    if r.get("branches") is not None or r.get("events") is not None:
        s = r["system"]
        lines.append("  system FORM: " + ("no design point" if s is None else
                     f"{s['p_failure']:.4e} over {s['design_points']} design point(s), "
                     f"Ditlevsen's bounds [{s['bounds'][0]:.4e}, {s['bounds'][1]:.4e}]"))
    return "\n".join(lines)
