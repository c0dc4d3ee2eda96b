"""The vehicle in flight: ``vehicle show``, ``sweep``, ``model-form``, ``thrust-sweep``,
``terms`` (docs/vehicle-format.md, docs/analysis-*.md)."""

import argparse

from workflows.cli.options import (
    bounded,
    parse_profile,
    parse_range,
    print_json,
    printable,
    vehicle_and_params,
    vehicle_options,
)


def register(sub) -> None:
    p = sub.add_parser("vehicle", help="vehicle definitions")
    vsub = p.add_subparsers(dest="vehicle_command", required=True)
    p = vsub.add_parser("show", help="mass, centre of mass, thrust, frequencies, assumptions")
    vehicle_options(p)
    p.set_defaults(func=show)

    p = sub.add_parser("sweep", help="Mach sweep along the trajectory at maximum thrust")
    vehicle_options(p)
    p.add_argument("--mach", default="0.05:2.8", metavar="A:B")
    p.add_argument("--points", type=bounded(2, 10_000), default=111,
                   help="sweep points for the branches")
    p.add_argument("--method", choices=("full", "reduced"), default="full",
                   help="eigen-solver of the onset search")
    p.add_argument("--pc-profile", metavar="M:RATIO,...",
                   help="chamber pressure ratio p_c(M)/p_c, piecewise linear")
    p.add_argument("--plot", metavar="FILE.png")
    p.add_argument("--gradient", action="store_true",
                   help="also dM*/dtheta of the onset for every parameter")
    p.set_defaults(func=sweep)

    p = sub.add_parser("model-form", help="the elastic onset, rigid-body onset and rigid "
                                          "pitch eigenvalue under each model-form preset")
    vehicle_options(p)
    p.add_argument("--mach", default="0.05:2.8", metavar="A:B")
    p.add_argument("--pc-profile", metavar="M:RATIO,...",
                   help="chamber pressure ratio p_c(M)/p_c, piecewise linear")
    p.set_defaults(func=model_form)

    p = sub.add_parser("thrust-sweep", help="eigenvalues against thrust at a fixed speed, "
                                            "with and without the velocity terms")
    vehicle_options(p)  # of --set, only stiffness_scale matters: aero off, thrust swept
    p.add_argument("--speed", type=float, required=True, metavar="C", help="m/s")
    p.add_argument("--q", default="0:12", metavar="A:B", help="range of Q/pi^2")
    p.add_argument("--points", type=bounded(2, 10_000), default=61)
    p.add_argument("--plot", metavar="FILE.png")
    p.set_defaults(func=thrust_sweep)

    p = vsub.add_parser("databook", help="the vehicle as a flight-control data book: rigid "
                                         "coefficients and bending modes at flight states "
                                         "(docs/vehicle-format.md)")
    vehicle_options(p)
    p.add_argument("--mach", default="0.05:2.8", metavar="A:B")
    p.add_argument("--points", type=bounded(1, 500), default=5, help="flight states")
    p.add_argument("--modes", type=bounded(1, 14), default=4, help="bending modes")
    p.add_argument("--terms", choices=("all", "beam"), default="all",
                   help="the matrices the modes come from: every term of the model form "
                        "(default), or the free beam's alone (M_T, M_R, K_E, C_s: the split "
                        "into rigid body and modes exact)")
    p.add_argument("--csv", action="store_true", help="one row per flight point and mode")
    p.add_argument("--out", metavar="FILE", help="write here (atomically) instead of stdout")
    p.set_defaults(func=databook)

    p = sub.add_parser("terms", help="non-dimensional matrix term sizes (the paper's Table 3)")
    vehicle_options(p)
    p.add_argument("--mach", type=float, required=True, metavar="M")
    p.set_defaults(func=terms)


def show(args: argparse.Namespace) -> None:
    from fem.flight.ascent.states import vehicle_summary

    vehicle, params = vehicle_and_params(args)
    s = vehicle_summary(vehicle, params)
    if args.json:
        print_json(s.as_dict())
        return
    rows = [("vehicle", s.name), ("length", f"{s.length:.3f} m, {s.elements} elements"),
            ("lift-off mass", f"{s.mass:.1f} kg (propellant {s.propellant_mass:.1f} kg)"),
            ("centre of mass", f"{s.center_of_mass:.3f} m from the nose"),
            ("lift-off thrust", f"{s.thrust / 1e3:.1f} kN at {s.chamber_pressure / 1e6:.3f} MPa"),
            ("elastic frequencies", ", ".join(f"{w:.2f}" for w in s.elastic_frequencies)
             + " rad/s (at rest, undamped)"),
            ("burnout", f"t = {s.burnout_time:.3f} s, Mach {s.burnout_mach:.3f}"),
            ("cone half angle", f"{s.cone_half_angle_deg:.2f} deg"),
            ("damping ratio", f"{s.damping_ratio:.5f}"), ("model form", s.model["name"])]
    for t in s.tanks[::-1]:
        rows.insert(3, (f"tank {t['name']}", f"{t['liquid']:.1f} kg, {t['depth']:.3f} m deep; "
                        f"slosh {t['slosh_mass']:.1f} kg at {t['slosh_frequency']:.2f} rad/s "
                        "(lift-off)"))
    if s.point_masses:
        rows.insert(3, ("point masses", "; ".join(
            f"{m['name']} {m['mass']:.1f} kg at {m['station']:g} m" for m in s.point_masses)))
    for name, value in rows:
        print(f"{name:<20} {printable(value)}")
    if s.assumptions:
        print("assumptions:")
        for line in s.assumptions:
            print(f"  - {printable(line)}")


def format_onset(o: dict, closed: bool = False) -> str:
    """An onset dict (``mach, type, branch, frequency, censored, at_start``) in words
    (``closed``: the closed loop's, whose branch is named apart)."""
    if o["censored"]:
        return f"none up to Mach {o['mach']:.4f} (censored)"
    where = (f"Mach {o['mach']:.4f} (unstable at the sweep start)" if o["at_start"]
             else f"Mach {o['mach']:.4f}")
    of = "" if closed else f" of bending mode {o['branch']}"
    return f"{where}, {o['type']}{of}, frequency {o['frequency']:.3f} rad/s"


def sweep(args: argparse.Namespace) -> None:
    from fem.flight.studies.sweep import mach_sweep

    lo, hi = parse_range(args.mach, "--mach")
    vehicle, params = vehicle_and_params(args)
    result_sweep = mach_sweep(vehicle, params, mach_min=lo, mach_max=hi, n_points=args.points,
                              method=args.method, profile=parse_profile(args.pc_profile),
                              gradient=args.gradient)
    result = result_sweep.as_dict()
    if args.plot:
        from workflows.reports.plots import root_locus

        root_locus(result_sweep, args.plot, title=vehicle.spec.name)
        result["plot"] = str(args.plot)
    if args.json:
        print_json(result)
        return
    o, r = result["onset"], result["rigid_onset"]
    print(f"model form: {vehicle.model.name}")
    if result["closed_loop"]:  # a controlled vehicle: the closed loop's poles and onset
        branch = f", the {result['loop_branch']} branch" if result.get("loop_branch") else ""
        print(f"closed-loop onset: {format_onset(o, closed=True)}{branch}")
    else:
        print(f"elastic onset: {format_onset(o)}")
    if "gradient" in o:
        print("  dM*/dtheta: " + ("undefined (no crossing)" if None in o["gradient"].values()
                                  else ", ".join(f"{k} {v:.6g}" for k, v in o["gradient"].items())))
    if not result["closed_loop"]:  # the closed loop exempts no branch: one onset
        print(f"rigid-body onset: Mach {r['mach']:.4f} ({r['type'] or 'none in range'})")
    print(f"sweep Mach {result['mach_range'][0]:g}..{result['mach_range'][1]:.4f} "
          f"(burnout at Mach {result['burnout_mach']:.4f})")
    for b in result["branches"]:
        name = {"rigid": "rigid body", "actuator": "actuator",
                "slosh": f"slosh mode {b['branch']}"}.get(b["kind"], f"bending mode {b['branch']}")
        spans = ", ".join(f"{i['type']} {i['start']:.3f}..{i['end']:.3f}" for i in b["intervals"])
        print(f"  {name:<16} {spans or 'stable'}")
    if args.plot:
        print(f"plot: {args.plot}")


def model_form(args: argparse.Namespace) -> None:
    from fem.flight.studies.sweep import model_form_table

    lo, hi = parse_range(args.mach, "--mach")
    vehicle, params = vehicle_and_params(args)
    rows = [r.as_dict() for r in model_form_table(vehicle, params, mach_min=lo, mach_max=hi,
                                                  profile=parse_profile(args.pc_profile))]
    if args.json:
        print_json({"vehicle": vehicle.spec.name, "mach_range": [lo, hi], "presets": rows})
        return
    print(f"model forms of {vehicle.spec.name} (docs/model.md, 'Model form')")
    print(f"{'preset':<18} {'elastic onset':<58} {'rigid-body onset':<22} rigid pitch at rest")
    for r in rows:
        ro, pitch = r["rigid_onset"], r["rigid_pitch_at_rest"]
        rigid = f"Mach {ro['mach']:.4f} {ro['type'] or 'none'}"
        print(f"{r['model']:<18} {format_onset(r['onset']):<58} {rigid:<22} "
              f"{pitch[0]:+.4f} {pitch[1]:+.4f}i rad/s")


def thrust_sweep(args: argparse.Namespace) -> None:
    from fem.flight.studies.sweep import thrust_comparison

    lo, hi = parse_range(args.q, "--q")
    vehicle, params = vehicle_and_params(args)
    comparison = thrust_comparison(vehicle, args.speed, (lo, hi), n_points=args.points,
                                   stiffness_scale=float(params.stiffness_scale))
    result = comparison.as_dict()
    if args.plot:
        from workflows.reports.plots import thrust_locus

        thrust_locus([comparison.with_terms, comparison.without_terms], args.plot,
                     speed=args.speed)
        result["plot"] = str(args.plot)
    if args.json:
        print_json(result)
        return
    for key in ("with_velocity_terms", "without_velocity_terms"):
        r = result[key]
        where = ("none in range" if r["critical_q_over_pi2"] is None else
                 f"Q/pi^2 = {r['critical_q_over_pi2']:.4f} ({r['type']})")
        print(f"{key.replace('_', ' '):<24} first elastic instability: {where}")
    if args.plot:
        print(f"plot: {args.plot}")


def terms(args: argparse.Namespace) -> None:
    from fem.flight.studies.sweep import term_table

    vehicle, params = vehicle_and_params(args)
    table = term_table(vehicle, args.mach, params)
    if args.json:
        print_json({**table.as_dict(), "model": vehicle.model.as_dict()})
        return
    print(f"non-dimensional first entries at Mach {args.mach:g} (K / (rhoA c0^2 / l), "
          f"C / (rhoA c0), M / (rhoA l)), signed as they enter; model form "
          f"{vehicle.model.name}:")
    if table.held:
        print(f"  note: {table.held}")
    for r in table.rows:
        value = f"{r['value']:>14.6g}" if r["on"] else f"{'off':>14}"
        print(f"  {r['term'] + str(tuple(r['entry'])):<14} {value}   {r['element']}")


BEAM_TERMS = ("M_T", "M_R", "K_E", "C_s")


def databook(args: argparse.Namespace) -> None:
    """``lvstab vehicle databook``: YAML (a data-book vehicle file), ``--json`` or
    ``--csv``."""
    import yaml

    from fem.flight.databook.export import databook_of, databook_rows
    from fem.terms import ALL_TERMS
    from lvstab.errors import InputError
    from lvstab.jsonout import dumps

    if args.json and args.csv:
        raise InputError("--csv: give one of --json, --csv")
    lo, hi = parse_range(args.mach, "--mach")
    vehicle, params = vehicle_and_params(args)
    terms = vehicle.model.terms(ALL_TERMS) if args.terms == "all" else BEAM_TERMS
    book = databook_of(vehicle, params, mach_min=lo, mach_max=hi, points=args.points,
                       modes=args.modes, terms=terms)
    if args.json:
        text = dumps(book)[0] + "\n"
    elif args.csv:
        import io

        import pandas as pd

        buffer = io.StringIO()
        pd.DataFrame(databook_rows(book)).to_csv(buffer, index=False)
        text = buffer.getvalue()
    else:
        text = yaml.safe_dump(book, sort_keys=False, width=100)
    if args.out:
        from lvstab.storage import atomic_path

        with atomic_path(args.out) as tmp:
            tmp.write_text(text)
        print(f"wrote {args.out}")
        return
    print(text, end="")
