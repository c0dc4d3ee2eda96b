"""The ``lvstab`` command: a thin layer over the library API.

Each subcommand parses its arguments, calls one library function and prints a table
or, with ``--json``, one JSON document. Any :class:`lvstab.errors.LvstabError` becomes a
one-line message on standard error and exit code 2.
"""

import argparse
import json
import os
import sys
from collections.abc import Callable, Sequence

import numpy as np

from lvstab.errors import InputError, LvstabError

EXIT_INPUT = 2


def parse_range(text: str, option: str = "--range") -> tuple[float, float]:
    """``"A:B"`` with finite ``A < B``."""
    parts = text.split(":")
    try:
        lo, hi = (float(v) for v in parts)
    except ValueError:
        raise InputError(f"{option}: expected A:B with numbers A < B, got {text!r}") from None
    if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
        raise InputError(f"{option}: expected A:B with numbers A < B, got {text!r}")
    return lo, hi


def _print_json(data: object) -> None:
    print(json.dumps(data, indent=2))


def cmd_eig(args: argparse.Namespace) -> None:
    from fem.case import Case

    case = Case.load(args.case)
    if args.reduced is not None:
        return _reduced_eig(case, args)
    values = case.eigenvalues()
    if args.json:
        _print_json({"eigenvalues": _pairs(values),
                     "nondimensional": case.spec.output.nondimensional})
        return
    unit = "lambda*" if case.spec.output.nondimensional else "lambda (1/s)"
    print(f"{'#':>4}  {'Re ' + unit:>22}  {'Im ' + unit:>22}")
    for i, v in enumerate(values[: args.count]):
        print(f"{i + 1:>4}  {v.real:>22.10g}  {v.imag:>22.10g}")
    _more(values.size, args.count)


def _reduced_eig(case, args: argparse.Namespace) -> None:
    """``eig --reduced K``: plain Galerkin values, corrected values and the estimate."""
    solution = case.reduced(args.reduced)
    plain, corrected = solution.values[0].numpy(), solution.corrected[0].numpy()
    error = solution.error[0].numpy()
    if args.json:
        _print_json({"eigenvalues": _pairs(plain), "corrected": _pairs(corrected),
                     "error_estimate": [None if np.isnan(e) else float(e) for e in error],
                     "nondimensional": case.spec.output.nondimensional,
                     "modes": args.reduced})
        return
    unit = "lambda*" if case.spec.output.nondimensional else "lambda (1/s)"
    print(f"first {args.reduced} stationary modes; corrected = plain + leading "
          f"modal-truncation term")
    print(f"{'#':>4}  {'Re ' + unit:>18}  {'Im ' + unit:>18}  {'Re corrected':>18}  "
          f"{'Im corrected':>18}  {'est. rel. error':>15}")
    for i, (v, w, e) in enumerate(zip(plain[: args.count], corrected, error, strict=False)):
        estimate = "-" if np.isnan(e) else f"{e:.2e}"
        print(f"{i + 1:>4}  {v.real:>18.10g}  {v.imag:>18.10g}  {w.real:>18.10g}  "
              f"{w.imag:>18.10g}  {estimate:>15}")
    _more(plain.size, args.count)


def _pairs(values: np.ndarray) -> list[list[float]]:
    return [[float(v.real), float(v.imag)] for v in values]


def _more(size: int, count: int) -> None:
    if size > count:
        print(f"({size - count} more; --count N or --json for all)")


def cmd_critical(args: argparse.Namespace) -> None:
    from fem.case import Case
    from fem.stability import critical_parameter

    lo, hi = parse_range(args.range)
    case = Case.load(args.case)
    crit, _ = critical_parameter(case.evaluator(args.vary), lo, hi, n_rigid=case.mesh.n_rigid)
    if args.json:
        _print_json(crit.as_dict())
        return
    if crit.censored:
        print(f"no elastic instability for {args.vary} in {lo:g}..{hi:g} (censored at {hi:g})")
    elif crit.at_start:
        print(f"unstable at the range start: {args.vary} {crit.value:.8g}  ({crit.type}, "
              f"branch {crit.branch}, frequency {crit.frequency:.6g}); lower the range start")
    else:
        print(f"critical {args.vary}: {crit.value:.8g}  ({crit.type}, branch {crit.branch}, "
              f"frequency {crit.frequency:.6g})")


def cmd_validate(args: argparse.Namespace) -> int:
    from fem.flight.checks import run_all

    results = run_all()
    if args.json:
        _print_json({"cases": [r.as_dict() for r in results]})
    else:
        print(format_validation(results, markdown=getattr(args, "markdown", False)))
    return 0 if all(r.passed for r in results) else 1


def format_validation(results: Sequence, *, markdown: bool = False) -> str:
    """The validation table as fixed-width text, or as a Markdown table."""
    def error(r) -> str:  # a bound case compares, it has no relative error
        return "bound" if r.rel_error is None else f"{r.rel_error:.2e}"

    if markdown:
        lines = ["| case | reference | computed | rel. error | pass |", "|---|---|---|---|---|"]
        lines += [f"| {r.name} | {r.reference:.10g} | {r.computed:.10g} | {error(r)} | "
                  f"{'yes' if r.passed else 'NO'} |" for r in results]
        return "\n".join(lines)
    width = max(len(r.name) for r in results)
    lines = [f"{'case':<{width}} {'reference':>14} {'computed':>14} {'rel. error':>11}  pass"]
    for r in results:
        lines.append(f"{r.name:<{width}} {r.reference:>14.8g} {r.computed:>14.8g} "
                     f"{error(r):>11}  {'yes' if r.passed else 'NO'}")
    return "\n".join(lines)


def _vehicle_and_params(args: argparse.Namespace):
    from fem.flight.parameters import parse_set
    from fem.flight.vehicle import load_vehicle

    return load_vehicle(args.vehicle).with_model(args.model), parse_set(args.set)


def parse_profile(text: str | None):
    """``--pc-profile "M:ratio,M:ratio,..."``: chamber pressure ratio against Mach."""
    from fem.flight.trajectory import constant_pressure, tabulated_profile

    if text is None:
        return constant_pressure
    try:
        pairs = [tuple(float(v) for v in item.split(":")) for item in text.split(",")]
        mach, ratio = zip(*pairs, strict=True)
    except ValueError:
        raise InputError("--pc-profile: expected MACH:RATIO pairs separated by commas, "
                         f"e.g. 0:1,1:1.5, got {text!r}") from None
    return tabulated_profile(list(mach), list(ratio))


def cmd_vehicle_show(args: argparse.Namespace) -> None:
    from fem.flight.states import vehicle_summary

    vehicle, params = _vehicle_and_params(args)
    summary = vehicle_summary(vehicle, params)
    if args.json:
        _print_json(summary)
        return
    rows = [("vehicle", summary["name"]), ("length", f"{summary['length']:.3f} m, "
                                           f"{summary['elements']} elements"),
            ("lift-off mass", f"{summary['mass']:.1f} kg (propellant "
                              f"{summary['propellant_mass']:.1f} kg)"),
            ("centre of mass", f"{summary['center_of_mass']:.3f} m from the nose"),
            ("lift-off thrust", f"{summary['thrust'] / 1e3:.1f} kN at "
                                f"{summary['chamber_pressure'] / 1e6:.3f} MPa"),
            ("elastic frequencies", ", ".join(f"{w:.2f}" for w in summary["elastic_frequencies"])
             + " rad/s (at rest, undamped)"),
            ("burnout", f"t = {summary['burnout_time']:.3f} s, Mach {summary['burnout_mach']:.3f}"),
            ("cone half angle", f"{summary['cone_half_angle_deg']:.2f} deg"),
            ("damping ratio", f"{summary['damping_ratio']:.5f}"),
            ("model form", summary["model"]["name"])]
    for name, value in rows:
        print(f"{name:<20} {value}")
    if summary["assumptions"]:
        print("assumptions:")
        for line in summary["assumptions"]:
            print(f"  - {line}")


def cmd_sweep(args: argparse.Namespace) -> None:
    from fem.flight.sweep import mach_sweep

    lo, hi = parse_range(args.mach, "--mach")
    vehicle, params = _vehicle_and_params(args)
    sweep = mach_sweep(vehicle, params, mach_min=lo, mach_max=hi, n_points=args.points,
                       method=args.method, profile=parse_profile(args.pc_profile))
    result = sweep.as_dict()
    if args.plot:
        from workflows.plots import root_locus

        root_locus(sweep, args.plot, title=vehicle.spec.name)
        result["plot"] = str(args.plot)
    if args.json:
        _print_json(result)
        return
    o, r = result["onset"], result["rigid_onset"]
    print(f"model form: {vehicle.model.name}")
    print(f"elastic onset: {format_onset(o)}")
    print(f"rigid-body onset: Mach {r['mach']:.4f} ({r['type'] or 'none in range'})")
    print(f"sweep Mach {result['mach_range'][0]:g}..{result['mach_range'][1]:.4f} "
          f"(burnout at Mach {result['burnout_mach']:.4f})")
    for b in result["branches"]:
        name = "rigid body" if b["kind"] == "rigid" else f"bending mode {b['branch']}"
        spans = ", ".join(f"{i['type']} {i['start']:.3f}..{i['end']:.3f}" for i in b["intervals"])
        print(f"  {name:<16} {spans or 'stable'}")
    if args.plot:
        print(f"plot: {args.plot}")


def format_onset(o: dict) -> str:
    """An onset dict (``mach, type, branch, frequency, censored, at_start``) in words."""
    if o["censored"]:
        return f"none up to Mach {o['mach']:.4f} (censored)"
    where = (f"Mach {o['mach']:.4f} (unstable at the sweep start)" if o["at_start"]
             else f"Mach {o['mach']:.4f}")
    return (f"{where}, {o['type']} of bending mode {o['branch']}, frequency "
            f"{o['frequency']:.3f} rad/s")


def cmd_model_form(args: argparse.Namespace) -> None:
    from fem.flight.sweep import model_form_table

    lo, hi = parse_range(args.mach, "--mach")
    vehicle, params = _vehicle_and_params(args)
    rows = [r.as_dict() for r in model_form_table(vehicle, params, mach_min=lo, mach_max=hi,
                                                  profile=parse_profile(args.pc_profile))]
    if args.json:
        _print_json({"vehicle": vehicle.spec.name, "mach_range": [lo, hi], "presets": rows})
        return
    print(f"model forms of {vehicle.spec.name} (docs/model.md, 'Model form')")
    print(f"{'preset':<18} {'elastic onset':<58} {'rigid-body onset':<22} rigid pitch at rest")
    for r in rows:
        ro, pitch = r["rigid_onset"], r["rigid_pitch_at_rest"]
        rigid = f"Mach {ro['mach']:.4f} {ro['type'] or 'none'}"
        print(f"{r['model']:<18} {format_onset(r['onset']):<58} {rigid:<22} "
              f"{pitch[0]:+.4f} {pitch[1]:+.4f}i rad/s")


def cmd_thrust_sweep(args: argparse.Namespace) -> None:
    from fem.flight.sweep import thrust_sweep

    lo, hi = parse_range(args.q, "--q")
    if not args.speed >= 0:
        raise InputError(f"--speed: expected a speed >= 0 in m/s, got {args.speed!r}")
    vehicle, params = _vehicle_and_params(args)
    sweeps = [thrust_sweep(vehicle, args.speed, (lo, hi), velocity_terms=v, n_points=args.points,
                           stiffness_scale=float(np.asarray(params.stiffness_scale)))
              for v in (True, False)]
    result = {"speed": args.speed, "q_over_pi2": sweeps[0].q_over_pi2.tolist()}
    for ts in sweeps:
        key = "with_velocity_terms" if ts.velocity_terms else "without_velocity_terms"
        s = ts.sweep
        start = s.values[0]
        modes = [j for j in np.flatnonzero(~s.rigid) if start[j].imag >= 0 and s.mode[j] <= 4]
        result[key] = {
            "critical_q_over_pi2": ts.critical, "type": ts.critical_type,
            "modes": {int(s.mode[j]): _pairs(s.values[:, j])
                      for j in sorted(modes, key=lambda j: s.mode[j])}}
    if args.plot:
        from workflows.plots import thrust_locus

        thrust_locus(sweeps, args.plot, speed=args.speed)
        result["plot"] = str(args.plot)
    if args.json:
        _print_json(result)
        return
    for key in ("with_velocity_terms", "without_velocity_terms"):
        r = result[key]
        where = ("none in range" if r["critical_q_over_pi2"] is None else
                 f"Q/pi^2 = {r['critical_q_over_pi2']:.4f} ({r['type']})")
        print(f"{key.replace('_', ' '):<24} first elastic instability: {where}")
    if args.plot:
        print(f"plot: {args.plot}")


def cmd_terms(args: argparse.Namespace) -> None:
    from fem.flight.sweep import term_table

    vehicle, params = _vehicle_and_params(args)
    table = term_table(vehicle, args.mach, params)
    if args.json:
        _print_json({**table.as_dict(), "model": vehicle.model.as_dict()})
        return
    print(f"non-dimensional first entries at Mach {args.mach:g} (K / (rhoA c0^2 / l), "
          f"C / (rhoA c0), M / (rhoA l)), signed as they enter; model form "
          f"{vehicle.model.name}:")
    if table.held:
        print(f"  note: {table.held}")
    for r in table.rows:
        value = f"{r['value']:>14.6g}" if r["on"] else f"{'off':>14}"
        print(f"  {r['term'] + str(tuple(r['entry'])):<14} {value}   {r['element']}")


def _campaign_runtime(args: argparse.Namespace) -> dict:
    return {"workers": args.workers, "scheduler": args.scheduler, "dashboard": args.dashboard,
            "progress": not args.no_progress}


def cmd_campaign_run(args: argparse.Namespace) -> None:
    from workflows.campaign import run
    from workflows.config import load_campaign, with_overrides

    config, base = load_campaign(args.config)
    config = with_overrides(config, samples=args.samples, seed=args.seed, chunk=args.chunk)
    campaign = run(config, args.out, base=base, **_campaign_runtime(args))
    _report_campaign(campaign.path, args.json)


def cmd_campaign_resume(args: argparse.Namespace) -> None:
    from workflows.campaign import resume

    campaign = resume(args.dir, **_campaign_runtime(args))
    _report_campaign(campaign.path, args.json)


def _report_campaign(path, as_json: bool) -> None:
    from workflows.campaign import summary

    result = summary(path)
    if as_json:
        _print_json(result)
    else:
        print(format_summary(result, path))


def format_summary(s: dict, path=None) -> str:
    low, high = s["p_failure_ci"]
    lines = [f"campaign {path}" if path else "campaign",
             f"  samples            {s['n']} computed of {s['samples']}"
             + (f", {s['errors']} failed solves" if s["errors"] else ""),
             f"  P(onset < {s['m_req']:g})     {s['p_failure']:.4f}  "
             f"(95 % Clopper-Pearson {low:.4f} .. {high:.4f}; {s['failed']} of {s['n']})",
             f"  onset Mach         mean {s['onset_mean']:.4f} "
             f"[{s['onset_mean_ci'][0]:.4f}, {s['onset_mean_ci'][1]:.4f}], std "
             f"{s['onset_std']:.4f} [{s['onset_std_ci'][0]:.4f}, {s['onset_std_ci'][1]:.4f}]"]
    for name, q in s["onset_quantiles"].items():
        lines.append(f"  onset {name:<12} {q['value']:.4f} [{q['ci'][0]:.4f}, {q['ci'][1]:.4f}]")
    sh = s["shares"]
    lines.append(f"  shares             flutter {sh['flutter']:.3f}, divergence "
                 f"{sh['divergence']:.3f}, censored {sh['censored']:.3f}, unstable at the "
                 f"sweep start {sh['at_start']:.3f}")
    lines.append("  convergence        " + "  ".join(
        f"N={r['n']}: {r['p_failure']:.3f}" for r in s["convergence"]))
    if not s["complete"]:
        lines.append("  (incomplete: lvstab campaign resume DIR computes the rest)")
    return "\n".join(lines)


def cmd_campaign_status(args: argparse.Namespace) -> None:
    from workflows.campaign import status

    result = status(args.dir)
    if args.json:
        _print_json(result)
        return
    print(f"{result['path']}: {result['status']}; {result['computed']} of {result['samples']} "
          f"samples in {result['chunks'] - result['chunks_missing']} of {result['chunks']} "
          f"chunks, {result['failed']} failed; design {result['design']}, seed "
          f"{result['seed']}, created {result['created']}")


def cmd_campaign_summary(args: argparse.Namespace) -> None:
    _report_campaign(args.dir, args.json)


def cmd_surrogate_train(args: argparse.Namespace) -> None:
    from surrogates.jobs import train_campaign

    result = train_campaign(args.dir, args.out, test=args.test)
    if args.json:
        _print_json(result)
        return
    print(f"model: {result['model']}  (trained on {result['splits']['train']} runs, "
          f"validated on {result['splits']['validation']}, tested on {result['splits']['test']})")
    rows = [("RMSE", "rmse"), ("MAE", "mae"), ("R^2", "r2"), ("max error", "max_error"),
            ("95 % interval coverage", "coverage95"),
            ("RMSE, quadratic response surface", "rmse_quadratic"),
            ("RMSE, Gaussian process", "rmse_gp")]
    for label, key in rows:
        print(f"  {label:<34} {result[key]:.6g}")
    if "separate_test" in result:
        t = result["separate_test"]
        print(f"  separate campaign ({t['n']} runs): RMSE {t['rmse']:.6g}, R^2 {t['r2']:.6g}, "
              f"coverage {t['coverage95']:.3f}")


def cmd_surrogate_predict(args: argparse.Namespace) -> None:
    import pandas as pd

    from surrogates.model import OnsetSurrogate

    model = OnsetSurrogate.load(args.model)
    if (args.input is None) == (not args.set):
        raise InputError("surrogate predict: give either --set NAME=VALUE ... or --input FILE")
    if args.input is not None:
        frame = _read_table(args.input)
    else:
        values = {}
        for item in args.set:
            name, sep, text = item.partition("=")
            if not sep or name not in model.domain.names:
                raise InputError(f"--set: expected NAME=VALUE with NAME one of "
                                 f"{', '.join(model.domain.names)}, got {item!r}")
            try:
                values[name] = [float(text)]
            except ValueError:
                raise InputError(f"--set {name}: expected a number, got {text!r}") from None
        frame = pd.DataFrame(values)
    result = model.predict(frame)
    if args.output is not None:
        _write_table(pd.concat([frame.reset_index(drop=True), result.reset_index(drop=True)],
                               axis=1), args.output)
        print(f"{len(result)} predictions -> {args.output}")
        return
    if args.json:
        _print_json(result.to_dict(orient="records"))
        return
    print(result.to_string(index=False))


def _read_table(path: str):
    import pandas as pd

    if not path.endswith((".csv", ".parquet")):
        raise InputError(f"--input: expected a .csv or .parquet file, got {path!r}")
    try:
        return pd.read_csv(path) if path.endswith(".csv") else pd.read_parquet(path)
    except FileNotFoundError:
        raise InputError(f"--input: no such file {path!r}") from None


def _write_table(frame, path: str) -> None:
    from lvstab.storage import atomic_path

    if not path.endswith((".csv", ".parquet")):
        raise InputError(f"--output: expected a .csv or .parquet file, got {path!r}")
    with atomic_path(path) as tmp:
        frame.to_csv(tmp, index=False) if path.endswith(".csv") else frame.to_parquet(tmp)


def cmd_surrogate_refine(args: argparse.Namespace) -> None:
    from surrogates.jobs import refine
    from workflows.cluster import dask_client

    with dask_client(workers=args.workers, scheduler=args.scheduler) as client:
        result = refine(args.dir, args.budget, client, model=args.model)
    if args.json:
        _print_json(result)
        return
    b, a = result["before"], result["after"]
    print(f"round {result['round']}: {result['added_runs']} FE runs added "
          f"({result['runs_total']} in all)")
    for label, r in (("before", b), ("after", a)):
        print(f"  {label:<7} P(onset < M_req) from the surrogate {r['p_surrogate']:.5f}, "
              f"interval {r['p_failure_ci'][0]:.5f} .. {r['p_failure_ci'][1]:.5f} "
              f"(uncertain band {r['band']:.5f})")
    print(f"  test RMSE {result['test']['rmse']:.6g}, coverage {result['test']['coverage95']:.3f}")


def cmd_surrogate_reliability(args: argparse.Namespace) -> None:
    from surrogates.jobs import reliability
    from workflows.cluster import dask_client

    with dask_client(workers=args.workers, scheduler=args.scheduler) as client:
        r = reliability(args.dir, client, model=args.model, n=args.samples,
                        max_verify=args.verify)
    if args.json:
        _print_json(r)
        return
    mc = r["plain_monte_carlo"]
    print(f"P(onset < {r['m_req']:g}):")
    print(f"  plain Monte Carlo ({mc['n']} FE runs)        {mc['p_failure']:.5f}  "
          f"[{mc['p_failure_ci'][0]:.5f}, {mc['p_failure_ci'][1]:.5f}]")
    print(f"  surrogate, {r['n']:.0e} samples, {r['verified']} band samples verified by FE "
          f"{r['p_failure']:.5f}  [{r['p_failure_ci'][0]:.5f}, {r['p_failure_ci'][1]:.5f}]")


def cmd_surrogate_sobol(args: argparse.Namespace) -> None:
    from surrogates.model import OnsetSurrogate
    from uq.sensitivity import sobol_indices
    from workflows.campaign import open_campaign

    campaign = open_campaign(args.dir)
    model = OnsetSurrogate.load(args.model or f"{args.dir}/surrogate")
    result = sobol_indices(model, campaign.config, n=args.samples)
    if args.json:
        _print_json(result)
        return
    print(f"{'parameter':<20} {'first order':>20} {'total order':>20}")
    for name, s in result.items():
        print(f"{name:<20} {s['S1']:>11.4f} +- {s['S1_conf']:.4f} {s['ST']:>11.4f} +- "
              f"{s['ST_conf']:.4f}")


def cmd_report(args: argparse.Namespace) -> None:
    from workflows.cluster import dask_client
    from workflows.report import build

    with dask_client(workers=args.workers, scheduler=args.scheduler) as client:
        page = build(args.dir, client, n_surrogate=args.samples, max_verify=args.verify)
    print(f"report: {page}")


def cmd_demo(args: argparse.Namespace) -> int:
    """The main job on the built-in default: campaign, surrogate, report, headline numbers."""
    import json
    from pathlib import Path

    from surrogates.jobs import train_campaign
    from workflows.campaign import create, execute, open_campaign
    from workflows.cluster import dask_client
    from workflows.config import default_campaign, with_overrides
    from workflows.report import build

    out = Path(args.out)
    config = with_overrides(default_campaign(), samples=args.samples)
    with dask_client(workers=args.workers) as client:
        if (out / "manifest.json").is_file():
            campaign = open_campaign(out)
            if campaign.config.normalised() != config.normalised():
                raise InputError(f"--out: {out} holds another campaign; choose another --out")
            print(f"lvstab demo: continuing the campaign in {out}", file=sys.stderr)
        else:
            print(f"lvstab demo: default campaign ({config.design.samples} samples, "
                  f"{args.workers} local dask workers) -> {out}", file=sys.stderr)
            campaign = create(config, out)
        execute(campaign, client)
        print("lvstab demo: training the surrogate", file=sys.stderr)
        metrics = train_campaign(out)
        print("lvstab demo: reliability report (10^6 surrogate samples, FE-verified band)",
              file=sys.stderr)
        page = build(out, client)
    s = json.loads((page.parent / "summary.json").read_text())
    mc, rel, nominal = s["campaign"], s["reliability"], s["nominal"]
    if args.json:
        _print_json({"report": str(page), "p_failure": mc["p_failure"],
                     "p_failure_ci": mc["p_failure_ci"], "p_failure_surrogate": rel["p_failure"],
                     "p_failure_surrogate_ci": rel["p_failure_ci"],
                     "nominal_onset": nominal["onset_mach"], "surrogate_rmse": metrics["rmse"],
                     "model": s["model"], "model_forms": s["model_forms"]})
        return 0
    print(f"report: {page}")
    print(f"  P(onset < {mc['m_req']:g})  Monte Carlo {mc['p_failure']:.4f} "
          f"[{mc['p_failure_ci'][0]:.4f}, {mc['p_failure_ci'][1]:.4f}] ({mc['n']} FE runs); "
          f"surrogate-assisted {rel['p_failure']:.4f} "
          f"[{rel['p_failure_ci'][0]:.4f}, {rel['p_failure_ci'][1]:.4f}]")
    print(f"  onset Mach: median {mc['onset_quantiles']['q50']['value']:.4f}, 5 % below "
          f"{mc['onset_quantiles']['q05']['value']:.4f}; nominal vehicle "
          f"{nominal['onset_mach']:.4f} ({nominal['type']})")
    print(f"  surrogate test RMSE {metrics['rmse']:.2e} Mach, coverage "
          f"{metrics['coverage95']:.3f}; most influential: {s['sobol_ranking'][0]}")
    forms = "; ".join(f"{r['model']} " + ("none" if r["onset"]["censored"] else
                                          f"{r['onset']['mach']:.4f}")
                      for r in s["model_forms"])
    print(f"  model form {s['model']['name']}; nominal onset under each preset: {forms}")
    return 0


def _model_name(text: str) -> str:
    """``--model``: a preset name (the allowed ones in the message otherwise)."""
    from fem.flight.model_form import PRESET_NAMES

    if text not in PRESET_NAMES:
        raise argparse.ArgumentTypeError(f"expected one of {', '.join(PRESET_NAMES)}, "
                                         f"got {text!r}")
    return text


class Parser(argparse.ArgumentParser):
    """argparse with the project's one-line errors (exit code 2, no usage dump)."""

    def error(self, message: str):
        where = self.prog.removeprefix("lvstab").strip()
        print(f"lvstab: error: {where + ': ' if where else ''}{message} "
              f"(see {self.prog} --help)", file=sys.stderr)
        raise SystemExit(EXIT_INPUT)


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="lvstab", description="Probabilistic stability analysis of flexible launch vehicles")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("eig", help="state-space eigenvalues of a case file, by modulus")
    p.add_argument("case", help="case YAML file (docs/case-format.md)")
    p.add_argument("--json", action="store_true")
    p.add_argument("--count", type=int, default=20, help="rows to print (table only)")
    p.add_argument("--reduced", type=int, default=None, metavar="K",
                   help="solve in the first K undamped stationary modes, with the "
                        "truncation correction and its error estimate")
    p.set_defaults(func=cmd_eig)

    p = sub.add_parser("critical", help="critical load multiplier or speed of a case file")
    p.add_argument("case", help="case YAML file (docs/case-format.md)")
    p.add_argument("--vary", choices=("load", "speed"), required=True)
    p.add_argument("--range", required=True, metavar="A:B")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_critical)

    p = sub.add_parser("validate", help="run the validation suite (docs/validation.md)")
    p.add_argument("--json", action="store_true")
    p.add_argument("--markdown", action="store_true", help="print the table as Markdown")
    p.set_defaults(func=cmd_validate)

    def vehicle_options(p: argparse.ArgumentParser) -> None:
        p.add_argument("--vehicle", default=None, metavar="FILE",
                       help="vehicle YAML (docs/vehicle-format.md); default: the built-in one")
        p.add_argument("--set", action="append", metavar="NAME=VALUE",
                       help="uncertain parameter: stiffness_scale, normal_force_scale, "
                            "nose_drag_scale, friction_scale, chamber_pressure (Pa)")
        p.add_argument("--model", metavar="NAME", type=_model_name,
                       help="model form: paper (default), consistent-loads or body-frame "
                            "(docs/model.md); default: the vehicle file's own")
        p.add_argument("--json", action="store_true")

    p = sub.add_parser("vehicle", help="vehicle definitions")
    vsub = p.add_subparsers(dest="vehicle_command", required=True)
    p = vsub.add_parser("show", help="mass, centre of mass, thrust, frequencies, assumptions")
    vehicle_options(p)
    p.set_defaults(func=cmd_vehicle_show)

    p = sub.add_parser("sweep", help="Mach sweep along the trajectory at maximum thrust")
    vehicle_options(p)
    p.add_argument("--mach", default="0.05:2.8", metavar="A:B")
    p.add_argument("--points", type=int, default=111, help="sweep points for the branches")
    p.add_argument("--method", choices=("full", "reduced"), default="full",
                   help="eigen-solver of the onset search")
    p.add_argument("--pc-profile", metavar="M:RATIO,...",
                   help="chamber pressure ratio p_c(M)/p_c, piecewise linear")
    p.add_argument("--plot", metavar="FILE.png")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("model-form", help="the elastic onset, rigid-body onset and rigid "
                                          "pitch eigenvalue under each model-form preset")
    vehicle_options(p)
    p.add_argument("--mach", default="0.05:2.8", metavar="A:B")
    p.add_argument("--pc-profile", metavar="M:RATIO,...",
                   help="chamber pressure ratio p_c(M)/p_c, piecewise linear")
    p.set_defaults(func=cmd_model_form)

    p = sub.add_parser("thrust-sweep", help="eigenvalues against thrust at a fixed speed, "
                                            "with and without the velocity terms")
    vehicle_options(p)  # of --set, only stiffness_scale matters: aero off, thrust swept
    p.add_argument("--speed", type=float, required=True, metavar="C", help="m/s")
    p.add_argument("--q", default="0:12", metavar="A:B", help="range of Q/pi^2")
    p.add_argument("--points", type=int, default=61)
    p.add_argument("--plot", metavar="FILE.png")
    p.set_defaults(func=cmd_thrust_sweep)

    p = sub.add_parser("terms", help="non-dimensional matrix term sizes (the paper's Table 3)")
    vehicle_options(p)
    p.add_argument("--mach", type=float, required=True, metavar="M")
    p.set_defaults(func=cmd_terms)

    def runtime_options(p: argparse.ArgumentParser) -> None:
        p.add_argument("--workers", type=int, default=2, help="local dask workers (default 2)")
        p.add_argument("--scheduler", metavar="ADDRESS",
                       help="an existing dask scheduler, e.g. tcp://10.0.0.5:8786")
        p.add_argument("--dashboard", action="store_true", help="local cluster dashboard on")
        p.add_argument("--no-progress", action="store_true")
        p.add_argument("--json", action="store_true")

    p = sub.add_parser("campaign", help="Monte Carlo campaigns")
    csub = p.add_subparsers(dest="campaign_command", required=True)
    p = csub.add_parser("run", help="draw the samples and compute their onset Mach")
    p.add_argument("config", nargs="?", help="campaign YAML; default: the built-in campaign")
    p.add_argument("--out", required=True, metavar="DIR")
    p.add_argument("--samples", type=int)
    p.add_argument("--seed", type=int)
    p.add_argument("--chunk", type=int, help="samples per task (default 16)")
    runtime_options(p)
    p.set_defaults(func=cmd_campaign_run)
    p = csub.add_parser("resume", help="compute what an interrupted campaign is missing")
    p.add_argument("dir")
    runtime_options(p)
    p.set_defaults(func=cmd_campaign_resume)
    p = csub.add_parser("status", help="what a campaign directory holds")
    p.add_argument("dir")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_campaign_status)
    p = csub.add_parser("summary", help="failure probability and onset statistics")
    p.add_argument("dir")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_campaign_summary)

    p = sub.add_parser("surrogate", help="the neural surrogate of the onset Mach")
    ssub = p.add_subparsers(dest="surrogate_command", required=True)
    p = ssub.add_parser("train", help="train on a campaign; print test metrics")
    p.add_argument("dir", help="campaign directory")
    p.add_argument("--out", metavar="MODEL", help="model directory (default DIR/surrogate)")
    p.add_argument("--test", metavar="DIR2", help="also test on another campaign")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_surrogate_train)
    p = ssub.add_parser("predict", help="onset Mach for given parameters")
    p.add_argument("model", help="model directory")
    p.add_argument("--set", action="append", metavar="NAME=VALUE")
    p.add_argument("--input", metavar="FILE.csv|.parquet")
    p.add_argument("--output", metavar="FILE.csv|.parquet")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_surrogate_predict)
    for name, func, help_text in (
            ("refine", cmd_surrogate_refine, "active learning: FE runs where it is unsure"),
            ("reliability", cmd_surrogate_reliability,
             "failure probability from 10^6 surrogate samples, verified by FE")):
        p = ssub.add_parser(name, help=help_text)
        p.add_argument("dir", help="campaign directory")
        p.add_argument("--model", metavar="MODEL")
        if name == "refine":
            p.add_argument("--budget", type=int, required=True, metavar="N")
        else:
            p.add_argument("--samples", type=int, default=10**6)
            p.add_argument("--verify", type=int, default=256, help="FE runs in the band")
        p.add_argument("--workers", type=int, default=2)
        p.add_argument("--scheduler", metavar="ADDRESS")
        p.add_argument("--json", action="store_true")
        p.set_defaults(func=func)
    p = ssub.add_parser("sobol", help="first and total order Sobol indices (SALib)")
    p.add_argument("dir", help="campaign directory")
    p.add_argument("--model", metavar="MODEL")
    p.add_argument("--samples", type=int, default=8192)
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_surrogate_sobol)

    p = sub.add_parser("report", help="reliability report: DIR/report/index.html")
    p.add_argument("dir", help="campaign directory")
    p.add_argument("--samples", type=int, default=10**6, help="surrogate samples")
    p.add_argument("--verify", type=int, default=256, help="FE runs in the uncertain band")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--scheduler", metavar="ADDRESS")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("demo", help="the main job on the built-in defaults")
    p.add_argument("--out", default="runs/default", metavar="DIR")
    p.add_argument("--samples", type=int, help="scale the default 512 samples")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_demo)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    func: Callable[[argparse.Namespace], int | None] = args.func
    try:
        code = int(func(args) or 0)
        sys.stdout.flush()
        return code
    except LvstabError as exc:
        print(f"lvstab: error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except BrokenPipeError:  # output piped into `head` and the like: stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1


if __name__ == "__main__":
    sys.exit(main())
