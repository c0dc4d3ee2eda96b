"""The attitude loop: ``lvstab margins`` (docs/control.md)."""

import argparse

from workflows.cli.options import (
    bounded,
    parse_range,
    parse_set,
    print_json,
    vehicle_and_params,
    vehicle_options,
)


def register(sub) -> None:
    p = sub.add_parser("margins", help="stability margins of a controlled vehicle along its "
                                       "trajectory (docs/control.md)")
    vehicle_options(p)
    p.add_argument("--mach", default=None, metavar="A:B", help="default 0.05:2.8 (a data "
                   "book: its own flight points)")
    p.add_argument("--points", type=bounded(2, 2000), default=None,
                   help="flight states (default 60; a data book: its own points, or this "
                        "many between its first and last)")
    p.add_argument("--method", choices=("reduced", "full"), default="reduced")
    p.add_argument("--plot", metavar="FILE.png", help="margins against Mach; beside it "
                   "FILE-nichols.png, the Nichols and Bode plots at maximum dynamic pressure")
    p.add_argument("--station-sweep", metavar="SENSOR=A:B:N",
                   help="rate_gyro=A:B:N or attitude_sensor=A:B:N: each bending mode's "
                        "margin against the sensor's station (the placement plot)")
    p.add_argument("--frequency-rule", action="store_true",
                   help="the margins at the worst corner of the first bending frequency "
                        "+-10 %% and the higher ones +-20 %%")
    p.set_defaults(func=margins)

    p = sub.add_parser("locus", help="root locus of the attitude loop against its gain "
                                     "at one flight state (docs/control.md)")
    vehicle_options(p)
    p.add_argument("--gain", default="0.05:20", metavar="A:B",
                   help="the range of gain_scale (default 0.05:20), log-spaced")
    p.add_argument("--points", type=bounded(20, 20000), default=400, help="gains tracked")
    p.add_argument("--at", type=float, default=None, metavar="X",
                   help="the flight state: Mach (a segment vehicle; default its maximum "
                        "dynamic pressure) or the data book's time or Mach (default its "
                        "only point)")
    p.add_argument("--mark", default=None, metavar="G1,G2,...",
                   help="gains whose closed-loop poles are marked and listed")
    p.add_argument("--method", choices=("reduced", "full"), default="reduced")
    p.add_argument("--plot", metavar="FILE.png", help="the locus, marks and crossings")
    p.set_defaults(func=locus)


def parse_stations(text: str) -> tuple[str, "object"]:
    """``SENSOR=A:B:N`` as the sensor's name and `N` stations from A to B."""
    import numpy as np

    from lvstab.errors import InputError

    name, _, spec = text.partition("=")
    try:
        a, b, n = spec.split(":")
        a, b, n = float(a), float(b), int(n)
    except ValueError:
        raise InputError(f"--station-sweep: expected SENSOR=A:B:N, got {text!r}") from None
    if not (np.isfinite(a) and np.isfinite(b) and a < b and 2 <= n <= 1000):
        raise InputError(f"--station-sweep: expected A < B and N in 2..1000, got {text!r}")
    return name, np.linspace(a, b, n)


def book_of(args: argparse.Namespace):
    """The data book ``--vehicle`` names (``--set`` its paths), or None for a segment
    vehicle."""
    from fem.flight.databook.plant import is_databook_file, load_book
    from lvstab.errors import InputError

    if not is_databook_file(args.vehicle):
        return None
    if getattr(args, "model", None):
        raise InputError("--model: a data book has no model form (its coefficients are "
                         "the book's)")
    if getattr(args, "method", "reduced") != "reduced":
        raise InputError("--method: a data book is modal already; no --method")
    values = parse_set(args.set, None, positive=False)
    plain = [k for k in values if "/" not in k]
    if plain:
        raise InputError(f"--set {plain[0]}: a data book takes paths such as "
                         "flight_points/0/modes/0/frequency or control/gain_scale")
    return load_book(args.vehicle, values)


def margins(args: argparse.Namespace) -> None:
    from fem.flight.studies.margin_studies import frequency_rule, station_sweep, vehicle_margins

    book = book_of(args)
    if book is not None:
        return book_margins_command(args, book)
    args.points = 60 if args.points is None else args.points
    lo, hi = parse_range(args.mach or "0.05:2.8", "--mach")
    vehicle, params = vehicle_and_params(args)
    common = {"mach_min": lo, "mach_max": hi, "method": args.method}
    stations = parse_stations(args.station_sweep) if args.station_sweep else None
    result = vehicle_margins(vehicle, params, points=args.points, **common)
    if stations is not None:
        result["station_sweep"] = station_sweep(vehicle, *stations, params, **common)
    if args.frequency_rule:
        result["frequency_rule"] = frequency_rule(vehicle, params, points=args.points, **common)
    if args.plot:
        from pathlib import Path

        from fem.flight.studies.margin_studies import loop_response
        from workflows.reports.control_plots import margins_plot, nichols_bode, placement_plot

        path = Path(args.plot)
        margins_plot(result, path, title=vehicle.spec.name)
        nichols = path.with_name(path.stem + "-nichols" + path.suffix)
        nichols_bode(loop_response(vehicle, params, method=args.method), nichols,
                     title=vehicle.spec.name)
        result["plots"] = [str(path), str(nichols)]
        if stations is not None:
            placement = path.with_name(path.stem + "-placement" + path.suffix)
            placement_plot(result["station_sweep"], placement, title=vehicle.spec.name)
            result["plots"].append(str(placement))
    if args.json:
        print_json(result)
        return
    print_margins(result)


def book_margins_command(args: argparse.Namespace, book) -> None:
    """``lvstab margins`` of a data book: at its flight points."""
    from fem.flight.databook.studies import book_frequency_rule, book_margins_dict
    from lvstab.errors import InputError

    for flag, name in ((args.mach, "--mach"), (args.station_sweep, "--station-sweep")):
        if flag is not None:
            raise InputError(f"{name}: a data book has its flight points and named "
                             "stations; not for a data book")
    result = book_margins_dict(book, args.points)
    if args.frequency_rule:
        result["frequency_rule"] = book_frequency_rule(book, args.points)
    if args.plot:
        from pathlib import Path

        from workflows.reports.control_plots import margins_plot

        result["plots"] = [str(margins_plot(result, Path(args.plot), title=book.name))]
    if args.json:
        print_json(result)
        return
    print_margins(result)


def locus(args: argparse.Namespace) -> None:
    import numpy as np

    from lvstab.errors import InputError

    lo, hi = parse_range(args.gain, "--gain")
    if lo <= 0:
        raise InputError(f"--gain: expected 0 < A < B (log-spaced gains), got {args.gain!r}")
    marks = None
    if args.mark:
        try:
            marks = np.array([float(g) for g in args.mark.split(",")])
        except ValueError:
            raise InputError(f"--mark: expected gains separated by commas, got "
                             f"{args.mark!r}") from None
        if not (np.isfinite(marks).all() and (marks > 0).all()):
            raise InputError(f"--mark: expected gains > 0, got {args.mark!r}")
    gains = np.unique(np.concatenate([np.geomspace(lo, hi, args.points),
                                      [] if marks is None else marks]))
    book = book_of(args)
    if book is not None:
        from fem.flight.databook.studies import book_locus

        result = book_locus(book, gains, args.at)
        name, where = book.name, {book.axis: float(args.at if args.at is not None
                                                   else book.points[0])}
    else:
        from fem.flight.studies.margin_studies import vehicle_locus

        vehicle, params = vehicle_and_params(args)
        result, mach = vehicle_locus(vehicle, params, gains, mach=args.at, method=args.method)
        name, where = vehicle.spec.name, {"mach": mach}
    out = {"vehicle": name, **where, **result.as_dict(marks)}
    if args.plot:
        from pathlib import Path

        from workflows.reports.control_plots import locus_plot

        title = f"{name} ({', '.join(f'{k} {v:g}' for k, v in where.items())})"
        out["plots"] = [str(locus_plot(result, Path(args.plot), marks=marks, title=title))]
    if args.json:
        print_json(out)
        return
    print_locus(out)


def print_locus(out: dict) -> None:
    where = ", ".join(f"{k} {out[k]:g}" for k in ("mach", "time") if k in out)
    print(f"{out['vehicle']}: root locus against gain_scale at {where}, gains "
          f"{out['gains'][0]:g}..{out['gains'][-1]:g} ({len(out['gains'])} tracked)")
    stable = out["stable_gains"]
    print("closed loop stable for gains: " + (", ".join(f"{a:.4g}..{b:.4g}" for a, b in stable)
                                             or "none in the range"))
    for c in out["crossings"]:
        what = {"into_rhp": "crosses into the right half plane",
                "into_lhp": "crosses into the left half plane",
                "unstable_at_start": "is unstable from the range's start"}[c["direction"]]
        print(f"  {c['branch']:<10} {what} at gain {c['gain']:.4f} ({c['frequency']:.3f} rad/s)")
    for b in out["branches"]:  # the slosh modes' paths: the third loop's to watch
        first, last = b["poles"][0], b["poles"][-1]
        if b["label"].startswith("slosh") and first[1] > 0:
            side = ("stays in the left half plane" if max(p[0] for p in b["poles"]) < 0
                    else "reaches the right half plane")
            print(f"  {b['label']:<10} from {first[0]:.3f}{first[1]:+.3f}j to "
                  f"{last[0]:.3f}{last[1]:+.3f}j: {side}")
    for mk in out.get("marks", []):
        upper = sorted((p for p in mk["poles"] if p[1] > 1e-9), key=lambda p: p[1])[:6]
        poles = ", ".join(f"{re:.3f}{im:+.3f}j" for re, im in upper)
        print(f"  gain {mk['gain']:g} ({'stable' if mk['stable'] else 'UNSTABLE'}): {poles}")
    for path in out.get("plots", []):
        print(f"plot: {path}")


def _fmt(v, unit: str) -> str:
    if v is None:
        return "none"
    return f"{1000 * v:.1f} ms" if unit == "s" else f"{v:.2f} {unit}"


def _requirement(name: str, m: dict, unit: str) -> str:
    need = m.get("requirement")
    if need is None:
        return "(reported)"
    return f"{'<=' if name == 'rigid_gain_margin_low_db' else '>='} {need:g} {unit}"


def _verdict(m: dict, unit: str) -> str:
    """``met``, ``SHORT by X`` (in the margin's unit), ``SHORT (no crossover)``, or
    nothing where there is no requirement."""
    if m.get("met") is None:
        return ""
    if m["met"]:
        return "met"
    return f"SHORT by {m['short_by']:.2f} {unit}" if m.get("short_by") is not None else \
        "SHORT (no crossover in its band)"


def print_margins(result: dict) -> None:
    axis = result.get("axis", "mach")
    label = "Mach" if axis == "mach" else "t (s)"
    print(f"{result['vehicle']} (model form {result['model']}), "
          f"{len(result[axis])} flight states, {label} {result[axis][0]:g}.."
          f"{result[axis][-1]:.3f}")
    o = result["closed_loop_onset"]
    where = ("none (censored)" if o["censored"] else
             f"{label} {o[axis]:.4f}, {o['type']} of the {o.get('loop_branch')} branch")
    print(f"closed-loop onset: {where}")
    print(f"{'margin':<28} {'minimum':>12} {'at ' + label:>8}  {'requirement':<13} verdict")
    for name, m in result["minimum"].items():
        unit = ("deg" if name.endswith("deg") or m.get("kind") == "phase" else
                "s" if name.endswith("_s") else "dB")
        kind = f" ({m['kind']})" if m.get("kind") else ""
        mach = "" if m[axis] is None else f"{m[axis]:.3f}"
        print(f"{name + kind:<28} {_fmt(m['value'], unit):>12} {mach:>8}  "
              f"{_requirement(name, m, unit):<13} {_verdict(m, unit)}".rstrip())
    if "station_sweep" in result:
        s = result["station_sweep"]
        print(f"{s['which']} station sweep: stations meeting every bending requirement: "
              + ", ".join(f"{x:.2f}" for x, ok in zip(s["stations"], zip(
                  *[b["meets"] for b in s["bending"]], strict=True), strict=True) if all(ok)))
        for node in s["slope_sign_changes"]:
            print(f"  bending {node['mode']}: slope changes sign at "
                  + ", ".join(f"{x:.2f}" for x in node["stations"]) + " m")
    if "frequency_rule" in result:
        f = result["frequency_rule"]
        print(f"frequency rule (first bending +-{100 * f['rule']['first']:.0f} %, higher "
              f"+-{100 * f['rule']['higher']:.0f} %, {f['corners']} corners): "
              + ", ".join(f"{k} {'met' if v else 'NOT met'}" for k, v in f["meets"].items()))
    for path in result.get("plots", []):
        print(f"plot: {path}")
