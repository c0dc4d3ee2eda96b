"""Modal tests: ``lvstab modal-test`` writes a synthetic one, ``lvstab calibrate`` learns
a campaign's stiffness from one (docs/calibration.md)."""

import argparse
import sys
from pathlib import Path

from workflows.cli.options import bounded, json_option, print_json, vehicle_and_params


def register(sub) -> None:
    p = sub.add_parser("calibrate", help="posterior of a campaign's stiffness inputs given a "
                                         "modal test (docs/calibration.md)")
    p.add_argument("campaign", nargs="?", metavar="CAMPAIGN.yaml",
                   help="campaign file whose prior is updated (default: the built-in "
                        "campaign; with --library alone: not needed)")
    p.add_argument("--test", required=True, metavar="TEST.yaml",
                   help="the modal test (docs/modal-test-format.md)")
    p.add_argument("--out", metavar="DIR", help="where posterior.parquet and "
                   "calibration.json go (a new directory); with --library alone: "
                   "library.json")
    p.add_argument("--samples", type=bounded(10, 10**6), metavar="N",
                   help="posterior samples written (default: every post-burn-in draw)")
    p.add_argument("--ess", type=bounded(10, 10**5), default=400, metavar="N",
                   help="effective sample size per input the sampler runs to (default 400)")
    p.add_argument("--max-steps", type=bounded(400, 10**6), default=20000, metavar="N",
                   help="steps per walker in all, at least 400: 200 burn-in steps and one "
                        "block of 200 (default 20000)")
    p.add_argument("--seed", type=int, metavar="S", help="default: the campaign's seed")
    p.add_argument("--library", metavar="DIR",
                   help="a finished campaign of this prior: its samples ranked by misfit "
                        "and reweighted to the posterior (alone: instead of the sampler)")
    p.add_argument("--top", type=bounded(1, 1000), default=10, metavar="N",
                   help="the library's best-matching samples listed (default 10)")
    json_option(p)
    p.set_defaults(func=calibrate)

    p = sub.add_parser("modal-test", help="write a synthetic modal test of a (perturbed) "
                                          "vehicle")
    p.add_argument("--vehicle", default=None, metavar="FILE",
                   help="the model the test names as its article (default: default)")
    p.add_argument("--set", action="append", metavar="PATH=VALUE",
                   help="the true article: the vehicle with a field changed, e.g. "
                        "'segments/stage 1/E_over_rho=2.77e7'; stiffness_scale=S scales EI")
    p.add_argument("--modes", type=bounded(1, 20), default=2)
    p.add_argument("--std-hz", type=float, default=0.05, metavar="HZ",
                   help="measurement standard deviation of each frequency (default 0.05)")
    p.add_argument("--error", choices=("normal", "lognormal"), default="normal")
    p.add_argument("--propellant", default="full", metavar="LOAD",
                   help="full, empty or the fraction on board (default full)")
    p.add_argument("--stations", metavar="X1,X2,...",
                   help="stations (m) where the shapes are measured; default: no shapes")
    p.add_argument("--shape-std", type=float, default=0.05, metavar="REL")
    p.add_argument("--seed", type=int, default=0, metavar="S")
    p.add_argument("--out", required=True, metavar="TEST.yaml")
    p.set_defaults(func=modal_test, model=None, json=False)


def calibrate(args: argparse.Namespace) -> int:
    from workflows.campaigns.modal_test import load_modal_test
    from workflows.studies.calibration import calibrate as run
    from workflows.studies.calibration import library

    test, test_base = load_modal_test(args.test)
    if args.campaign is None and args.library is not None:
        result = library(args.library, test, test_base, top=args.top)
        if args.out:
            from lvstab.storage import write_json

            write_json(args.out, result)
        if args.json:
            print_json(result)
        else:
            print(format_library(result))
        if "refused" in result:
            print(f"lvstab: calibrate: reweighting refused: {result['refused']}",
                  file=sys.stderr)
        return 0
    if args.out is None:
        from lvstab.errors import InputError

        raise InputError("--out: expected a new directory for posterior.parquet and "
                         "calibration.json")
    from workflows.campaigns.config import load_campaign
    from workflows.campaigns.directory import resolve_vehicle

    config, base = load_campaign(args.campaign)
    vehicle = resolve_vehicle(config, base)
    progress = None if args.json else _progress()
    result = run(config, vehicle, test, args.out, base=base, test_base=test_base,
                 samples=args.samples, seed=args.seed, target_ess=args.ess,
                 max_steps=args.max_steps, library_dir=args.library, progress=progress)
    if args.json:
        print_json(result)
    else:
        print(format_calibration(result))
    if not result["converged"]:
        print(f"lvstab: calibrate: the sampler stopped at --max-steps {args.max_steps} before "
              f"every input reached ESS {args.ess} with R-hat below 1.05", file=sys.stderr)
        return 1
    return 0


def _progress():
    def report(steps: int, ess: float) -> None:
        print(f"  steps {steps}: smallest ESS {ess:.0f}", file=sys.stderr, flush=True)
    return report


def modal_test(args: argparse.Namespace) -> None:
    import numpy as np

    from lvstab.errors import InputError
    from lvstab.schema import dump_yaml
    from lvstab.storage import atomic_path
    from workflows.campaigns.modal_test import propellant_load, synthetic_test

    vehicle, params = vehicle_and_params(args)
    scale = float(params.stiffness_scale) if np.ndim(params.stiffness_scale) == 0 else 1.0
    if scale != 1.0:
        from fem.flight.ascent.variants import with_values

        segments = {f"segments/{s.name}/E_over_rho": s.E_over_rho * scale
                    for s in vehicle.spec.segments}
        vehicle = with_values(vehicle, segments)
    try:
        text = args.propellant
        load = propellant_load(text if text in ("full", "empty") else float(text))
    except ValueError:
        raise InputError(f"--propellant: expected full, empty or a fraction 0..1, got "
                         f"{args.propellant!r}") from None
    if not (np.isfinite(args.std_hz) and args.std_hz > 0):
        raise InputError(f"--std-hz: expected a positive number, got {args.std_hz}")
    stations = None
    if args.stations:
        try:
            stations = [float(x) for x in args.stations.split(",")]
        except ValueError:
            raise InputError(f"--stations: expected X1,X2,... in m, got "
                             f"{args.stations!r}") from None
    data = synthetic_test(vehicle, modes=args.modes, std_hz=args.std_hz, seed=args.seed,
                          load=load, stations=stations, shape_std=args.shape_std,
                          error=args.error, vehicle_name=args.vehicle or "default")
    with atomic_path(args.out) as tmp:
        Path(tmp).write_text(dump_yaml(data))
    print(f"wrote {args.out}: modes " + ", ".join(
        f"{m['mode']} at {m['frequency_hz']:.4f} Hz" for m in data["modes"]))


def format_calibration(r: dict) -> str:
    """The calibration as the text the command prints."""
    s = r["sampler"]
    lines = [f"posterior of {len(r['inputs'])} stiffness input(s): {s['walkers']} walkers, "
             f"{s['steps']} steps after {s['burn']} burn-in, {s['evaluations']} evaluations "
             f"in {s['seconds']:.1f} s, acceptance {r['acceptance']['mean']:.2f}",
             f"  {'input':<28} {'prior mean':>11} {'prior std':>10} {'post mean':>11} "
             f"{'post std':>10} {'90 % interval':>23} {'ESS':>6} {'R-hat':>6}"]
    for n in r["inputs"]:
        p, q = r["prior"][n], r["posterior"][n]
        interval = f"[{q['q05']:.5g}, {q['q95']:.5g}]"
        lines.append(f"  {n:<28} {p['mean']:>11.5g} {p['std']:>10.3g} {q['mean']:>11.5g} "
                     f"{q['std']:>10.3g} {interval:>23} "
                     f"{r['ess'][n]:>6.0f} {r['rhat'][n]:>6.3f}")
    lines.append(f"  {'mode':<5} {'measured Hz':>12} {'prior model Hz':>15} "
                 f"{'posterior model Hz':>19} {'MAC':>5}")
    macs = {m["mode"]: m for m in r["mac"]["posterior_mean"]}
    for pr, po in zip(r["predictive"]["prior"], r["predictive"]["posterior"], strict=True):
        m = macs[po["mode"]]
        mac = f"{m['mac']:.3f}" if "mac" in m else "-"
        lines.append(f"  {po['mode']:<5} {po['measured_hz']:>12.4f} "
                     f"{pr['model']['mean']:>9.4f}±{pr['model']['std']:<5.3f} "
                     f"{po['model']['mean']:>13.4f}±{po['model']['std']:<5.3f} {mac:>5}"
                     + ("  ambiguous: " + "; ".join(m["reasons"]) if m["ambiguous"] else ""))
    if r.get("library"):
        lines.append(format_library(r["library"]))
    return "\n".join(lines)


def format_library(r: dict) -> str:
    """The library's ranking and reweighting as text."""
    lines = [f"library {r['campaign']}: {r['samples']} samples, weights' ESS {r['ess']:.1f}"]
    names = [k for k in r["ranking"][0] if k not in ("sample", "chi2")] if r["ranking"] else []
    lines.append(f"  {'sample':>7} {'chi2':>9} " + " ".join(f"{n:>28}" for n in names))
    for row in r["ranking"]:
        lines.append(f"  {row['sample']:>7} {row['chi2']:>9.3f} "
                     + " ".join(f"{row[n]:>28.6g}" for n in names))
    if "refused" in r:
        lines.append(f"  reweighting refused: {r['refused']}")
    else:
        p = r["probability"]
        lines.append(f"  P(onset < {p['m_req']:g}): prior {p['prior']:.4f}, reweighted "
                     f"{p['posterior']:.4f} [{p['posterior_interval'][0]:.4f}, "
                     f"{p['posterior_interval'][1]:.4f}]")
        for n, q in r["posterior"].items():
            lines.append(f"  {n:<28} posterior mean {q['mean']:.5g} ± "
                         f"{r['mean_std_error'][n]:.2g}, std {q['std']:.3g}")
    return "\n".join(lines)
