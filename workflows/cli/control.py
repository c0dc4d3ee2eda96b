"""The attitude loop: ``lvstab margins`` (docs/control.md)."""

import argparse

from workflows.cli.options import (
    bounded,
    parse_range,
    print_json,
    vehicle_and_params,
    vehicle_options,
)


def register(sub) -> None:
    p = sub.add_parser("margins", help="stability margins of a controlled vehicle along its "
                                       "trajectory (docs/control.md)")
    vehicle_options(p)
    p.add_argument("--mach", default="0.05:2.8", metavar="A:B")
    p.add_argument("--points", type=bounded(2, 2000), default=60, help="flight states")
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


def margins(args: argparse.Namespace) -> None:
    from fem.flight.margin_studies import frequency_rule, station_sweep, vehicle_margins

    lo, hi = parse_range(args.mach, "--mach")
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

        from fem.flight.margin_studies import loop_response
        from workflows.reports.plots import margins_plot, nichols_bode, placement_plot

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


def _fmt(v, unit: str) -> str:
    if v is None:
        return "none"
    return f"{1000 * v:.1f} ms" if unit == "s" else f"{v:.2f} {unit}"


def print_margins(result: dict) -> None:
    r = result["requirements"]
    print(f"{result['vehicle']} (model form {result['model']}), "
          f"{len(result['mach'])} flight states, Mach {result['mach'][0]:g}.."
          f"{result['mach'][-1]:.3f}")
    o = result["closed_loop_onset"]
    where = ("none (censored)" if o["censored"] else
             f"Mach {o['mach']:.4f}, {o['type']} of the {o.get('loop_branch')} branch")
    print(f"closed-loop onset: {where}")
    print(f"{'margin':<28} {'minimum':>12} {'at Mach':>8}  requirement")
    reqs = {"rigid_gain_margin_low_db": f"<= -{r['rigid_gain_db']:g} dB",
            "rigid_gain_margin_high_db": f">= {r['rigid_gain_db']:g} dB",
            "rigid_phase_margin_deg": f">= {r['rigid_phase_deg']:g} deg",
            "disk_gain_margin_db": "(disk margin)", "delay_margin_s": "(reported)"}
    for name, m in result["minimum"].items():
        unit = ("deg" if name.endswith("deg") or m.get("kind") == "phase" else
                "s" if name.endswith("_s") else "dB")
        req = reqs.get(name) or (f">= {r['bending_gain_db']:g} dB" if m.get("kind") == "gain"
                                 else f">= {r['bending_phase_deg']:g} deg")
        kind = f" ({m['kind']})" if m.get("kind") else ""
        mach = "" if m["mach"] is None else f"{m['mach']:.3f}"
        print(f"{name + kind:<28} {_fmt(m['value'], unit):>12} {mach:>8}  {req}")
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
