"""Monte Carlo campaigns: ``campaign run|resume|status|summary`` (docs/campaign-format.md)."""

import argparse

from workflows.cli.options import (
    MAX_SAMPLES,
    bounded,
    cluster_kwargs,
    cluster_options,
    json_option,
    number,
    print_json,
)


def register(sub) -> None:
    p = sub.add_parser("campaign", help="Monte Carlo campaigns")
    csub = p.add_subparsers(dest="campaign_command", required=True)
    p = csub.add_parser("run", help="draw the samples and compute their onset Mach")
    p.add_argument("config", nargs="?", help="campaign YAML; default: the built-in campaign")
    p.add_argument("--out", required=True, metavar="DIR")
    p.add_argument("--samples", type=bounded(1, MAX_SAMPLES))
    p.add_argument("--seed", type=int)
    p.add_argument("--chunk", type=bounded(1, 4096), help="samples per task (default 16)")
    p.add_argument("--gradients", action="store_true", default=None,
                   help="also store dM*/dtheta per sample (columns d_onset_d_<name>)")
    cluster_options(p, dashboard=True, progress=True)
    json_option(p)
    p.set_defaults(func=run)
    p = csub.add_parser("resume", help="compute what an interrupted campaign is missing")
    p.add_argument("dir")
    cluster_options(p, dashboard=True, progress=True)
    json_option(p)
    p.set_defaults(func=resume)
    p = csub.add_parser("status", help="what a campaign directory holds")
    p.add_argument("dir")
    json_option(p)
    p.set_defaults(func=status)
    p = csub.add_parser("summary", help="failure probability and onset statistics")
    p.add_argument("dir")
    json_option(p)
    p.set_defaults(func=summary)


def run(args: argparse.Namespace) -> None:
    from workflows.campaigns.config import load_campaign, with_overrides
    from workflows.campaigns.lifecycle import run as run_campaign

    config, base = load_campaign(args.config)
    config = with_overrides(config, samples=args.samples, seed=args.seed, chunk=args.chunk,
                            gradients=args.gradients)
    campaign = run_campaign(config, args.out, base=base, progress=not args.no_progress,
                            **cluster_kwargs(args))
    _report(campaign.path, args.json)


def resume(args: argparse.Namespace) -> None:
    from workflows.campaigns.lifecycle import resume as resume_campaign

    campaign = resume_campaign(args.dir, progress=not args.no_progress, **cluster_kwargs(args))
    _report(campaign.path, args.json)


def _report(path, as_json: bool) -> None:
    from workflows.campaigns.lifecycle import summary as campaign_summary

    result = campaign_summary(path).as_dict()
    print_json(result) if as_json else print(format_summary(result, path))


def _four(value: object) -> str:
    """The summary's four decimals, or ``-`` where the number does not exist."""
    return number(value, ".4f")


def _interval(ci: list) -> str:
    return f"[{_four(ci[0])}, {_four(ci[1])}]"


def format_summary(s: dict, path=None) -> str:
    """The summary's text form (docs/campaign-format.md lists the JSON keys); where a
    number does not exist (no run became unstable, no solve succeeded) it says so."""
    if s.get("kind") == "databook":
        return format_book_summary(s, path)
    low, high = s["p_failure_ci"]
    lines = [f"campaign {path}" if path else "campaign",
             f"  samples            {s['n']} computed of {s['samples']}"
             + (f", {s['errors']} failed solves" if s["errors"] else "")]
    if not s["n"]:
        lines.append("  no solve succeeded: no probability or onset statistics")
    else:
        lines.append(f"  P(onset < {s['m_req']:g})     {_four(s['p_failure'])}  "
                     f"(95 % Clopper-Pearson {_four(low)} .. {_four(high)}; "
                     f"{s['n_below']} of {s['n']})")
        censored = s["shares"]["censored"]
        unstable = s["n"] - round(censored * s["n"])
        if not unstable:
            lines.append(f"  onset Mach         none: no run became unstable before the "
                         f"sweep's end ({s['n']} of {s['n']} censored, share {censored:.3f})")
        else:
            lines.append(f"  onset Mach         mean {_four(s['onset_mean'])} "
                         f"{_interval(s['onset_mean_ci'])}, std {_four(s['onset_std'])} "
                         f"{_interval(s['onset_std_ci'])}"
                         + (f" (of the {unstable} runs that became unstable)"
                            if censored else ""))
        for name, q in s["onset_quantiles"].items():
            lines.append(f"  onset {name:<12} {_four(q['value'])} {_interval(q['ci'])}")
    sh = s["shares"]
    if s["n"]:
        lines.append(f"  shares             flutter {sh['flutter']:.3f}, divergence "
                     f"{sh['divergence']:.3f}, censored {sh['censored']:.3f}, unstable at "
                     f"the sweep start {sh['at_start']:.3f}")
        lines.append("  convergence        " + "  ".join(
            f"N={r['n']}: {number(r['p_failure'], '.3f')}" for r in s["convergence"]))
    if "control" in s:  # a controlled vehicle: the closed loop's onset and the margins
        lines.append("  flight control     P(event) over the solved samples, 95 % "
                     "Clopper-Pearson (requirements: docs/control.md)")
        for name, e in s["control"]["events"].items():
            lines.append(f"    {name:<18} {_four(e['p'])}  ({_four(e['ci95'][0])} .. "
                         f"{_four(e['ci95'][1])}; {e['failures']} of {e['n']})")
    if not s["complete"]:
        lines.append("  (incomplete: lvstab campaign resume DIR computes the rest)")
    return "\n".join(lines)


def format_book_summary(s: dict, path=None) -> str:
    """A data-book campaign's summary (workflows.campaigns.databook)."""
    o = s["closed_loop_onset"]
    unit = "s" if o["axis"] == "time" else "(Mach)"
    lines = [f"campaign {path} (a data-book vehicle)" if path else "campaign (a data book)",
             f"  samples            {s['n']} computed of {s['samples']}"
             + (f", {s['errors']} failed" if s["errors"] else ""),
             "  closed-loop onset  " + (
                 f"{o['runs']} of {s['n']} runs lose stability within the book's "
                 f"{o['axis']}, the earliest at {_four(o['min'])} {unit}" if o["runs"] else
                 "none: every run's closed loop is stable at every flight point"),
             "  flight control     P(event) over the solved samples, 95 % Clopper-Pearson "
             "(requirements: docs/control.md)"]
    for name, e in s["control"]["events"].items():
        lines.append(f"    {name:<20} {_four(e['p'])}  ({_four(e['ci95'][0])} .. "
                     f"{_four(e['ci95'][1])}; {e['failures']} of {e['n']})")
    if not s["complete"]:
        lines.append("  (incomplete: lvstab campaign resume DIR computes the rest)")
    return "\n".join(lines)


def status(args: argparse.Namespace) -> int:
    """Exit code 1 when a part is damaged or an input changed."""
    from workflows.campaigns.manifest import status as campaign_status

    s = campaign_status(args.dir)
    if args.json:
        print_json(s.as_dict())
    else:
        print(f"{s.path}: {s.status}; {s.computed} of {s.samples} samples in "
              f"{s.chunks - s.chunks_missing} of {s.chunks} chunks, {s.errors} failed solves; "
              f"design {s.design}, seed {s.seed}, created {s.created}")
        for label, names in (("missing", s.missing), ("damaged", s.damaged),
                             ("unverified", s.unverified), ("changed", s.changed_inputs)):
            if names:
                print(f"  {label}: {', '.join(names)}")
    return 0 if s.healthy else 1


def summary(args: argparse.Namespace) -> None:
    _report(args.dir, args.json)
