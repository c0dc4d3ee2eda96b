"""The vehicle in time: ``lvstab simulate`` (docs/simulate.md)."""

import argparse

from workflows.cli.options import (
    bounded,
    parse_range,
    print_json,
    vehicle_and_params,
    vehicle_options,
)


def register(sub) -> None:
    p = sub.add_parser("simulate", help="the vehicle's time-varying loop integrated along "
                                        "its trajectory (docs/simulate.md)")
    vehicle_options(p)
    p.add_argument("--window", metavar="A:B", help="seconds from lift-off (default: lift-off "
                                                   "to burnout)")
    p.add_argument("--dt", type=float, metavar="S", help="the step (default: 12 steps per "
                   "period of the fastest mode kept; refused below 4)")
    p.add_argument("--nodes", type=float, default=0.02, metavar="S",
                   help="the spacing of the flight's matrices in time (default 0.02 s)")
    p.add_argument("--modes", type=bounded(3, 40), default=6,
                   help="stationary modes kept (the two rigid ones among them; default 6)")
    p.add_argument("--method", choices=("reduced", "full"), default="reduced",
                   help="the structure: the reduced route's modes (default) or every mesh "
                        "dof (the exponential midpoint rule; slow)")
    p.add_argument("--open-loop", action="store_true", help="the loop left open (a "
                   "vehicle without a control block is always)")
    p.add_argument("--attitude", type=float, default=0.0, metavar="DEG",
                   help="initial attitude error (closed loop)")
    p.add_argument("--rate", type=float, default=0.0, metavar="DEG/S",
                   help="initial pitch rate (closed loop)")
    p.add_argument("--mode", metavar="I=A", help="initial displacement A of elastic mode I "
                   "(1 the first bending), e.g. 1=1e-3")
    p.add_argument("--command", metavar="DEG[@T]", help="an attitude command step of DEG "
                   "degrees at T s (default the window's start)")
    p.add_argument("--gust", metavar="SPEED:LENGTH:START",
                   help="a 1-cosine lateral gust: peak m/s, length m along the path, entered "
                        "at START s")
    p.add_argument("--wind", metavar="FILE.csv", help="a wind speed profile: columns "
                   "altitude_m, speed_m_s")
    p.add_argument("--stations", metavar="X,...", help="bending moment at these stations "
                   "(m from the nose)")
    p.add_argument("--margins", action="store_true", help="the time-domain gain and delay "
                   "margins beside the frozen-time minima (a controlled vehicle)")
    p.add_argument("--flutter", action="store_true", help="the open loop's first bending "
                   "mode in time against its frozen onset (the e-fold Mach)")
    p.add_argument("--plot", metavar="FILE.png", help="each output against time")
    p.add_argument("--csv", metavar="FILE.csv", help="the outputs and modal coordinates")
    p.set_defaults(func=simulate)


def simulate(args: argparse.Namespace) -> int:
    import numpy as np

    from fem.flight.transient.simulate import Inputs
    from workflows.studies.transient import run_simulation

    vehicle, params = vehicle_and_params(args)
    start, end = parse_range(args.window, "--window") if args.window else (0.0, None)
    inputs = Inputs(attitude=np.radians(args.attitude), rate=np.radians(args.rate),
                    **_mode(args.mode), **_command(args.command), gust=_gust(args.gust),
                    wind=_wind(args.wind))
    result, response = run_simulation(
        vehicle, params, start=start, end=end, dt=args.dt, node_step=_positive(
            args.nodes, "--nodes"), k=args.modes, loop=False if args.open_loop else None,
        method=args.method,
        inputs=inputs, stations=_stations(args.stations), margins=args.margins,
        flutter=args.flutter, csv=args.csv)
    if args.plot:
        from workflows.reports.transient_plots import response_plot

        response_plot(response.t, response.mach, response.outputs or {
            "first bending coordinate": response.modes[:, :, 2]}, args.plot,
            title=result["vehicle"])
        result["plot"] = args.plot
    if args.json:
        print_json(result)
    else:
        print(format_simulation(result))
    return 0


def _positive(value: float, option: str) -> float:
    from lvstab.errors import InputError

    if not value > 0:
        raise InputError(f"{option}: expected a number > 0, got {value:g}")
    return value


def _mode(text: str | None) -> dict:
    from lvstab.errors import InputError

    if text is None:
        return {}
    index, _, amplitude = text.partition("=")
    try:
        return {"mode": int(index), "mode_amplitude": float(amplitude)}
    except ValueError:
        raise InputError(f"--mode: expected I=A (an elastic mode 1, 2, ... and its "
                         f"displacement), got {text!r}") from None


def _command(text: str | None) -> dict:
    import numpy as np

    from lvstab.errors import InputError

    if text is None:
        return {}
    size, _, at = text.partition("@")
    try:
        return {"command": float(np.radians(float(size))),
                "command_time": float(at) if at else None}
    except ValueError:
        raise InputError(f"--command: expected DEG or DEG@T, got {text!r}") from None


def _gust(text: str | None):
    from fem.flight.transient.simulate import Gust
    from lvstab.errors import InputError

    if text is None:
        return None
    try:
        speed, length, start = (float(v) for v in text.split(":"))
    except ValueError:
        raise InputError(f"--gust: expected SPEED:LENGTH:START (m/s, m, s), got "
                         f"{text!r}") from None
    if not (length > 0 and start >= 0):
        raise InputError(f"--gust: expected a length > 0 m and a start >= 0 s, got {text!r}")
    return Gust(speed, length, start)


def _wind(path: str | None):
    import numpy as np
    import pandas as pd

    from lvstab.errors import InputError

    if path is None:
        return None
    try:
        table = pd.read_csv(path)
        h = table["altitude_m"].to_numpy(dtype=float)
        v = table["speed_m_s"].to_numpy(dtype=float)
    except (OSError, KeyError, ValueError, pd.errors.ParserError) as exc:
        raise InputError(f"--wind: {path}: expected a CSV file with columns altitude_m, "
                         f"speed_m_s ({type(exc).__name__})") from None
    if h.size < 2 or not np.all(np.diff(h) > 0) or not np.isfinite(v).all():
        raise InputError(f"--wind: {path}: expected at least two rows, altitudes "
                         "increasing, finite speeds")
    return h, v


def _stations(text: str | None) -> tuple:
    from lvstab.errors import InputError

    if not text:
        return ()
    try:
        return tuple(float(v) for v in text.split(","))
    except ValueError:
        raise InputError(f"--stations: expected X,... (m from the nose), got {text!r}") from None


def format_simulation(r: dict) -> str:
    """The result as the text the command prints."""
    lines = [f"{r['vehicle']}: {'closed' if r['closed'] else 'open'} loop, "
             f"{r['window'][0]:.3f}..{r['window'][1]:.3f} s (Mach {r['mach'][0]:.3f}.."
             f"{r['mach'][1]:.3f}), {r['steps']} steps of {r['dt'] * 1e3:.3f} ms, "
             + ("the full model" if r.get("method") == "full" else f"{r['modes']} modes")]
    lines.append(f"  {'output':<22} {'peak':>12} {'at t (s)':>9} {'Mach':>7}")
    for name, p in r["peaks"].items():
        lines.append(f"  {name:<22} {p['value']:>12.5g} {p['time']:>9.3f} {p['mach']:>7.3f}"
                     f"  {p['unit']}")
    d = r.get("divergence")
    if d is not None:
        verdict = (f"diverges from t = {d['start']:.3f} s (Mach {d['mach']:.3f})"
                   if d["diverged"] else "does not diverge")
        lines.append(f"  the response {verdict}: its envelope reaches {d['growth']:.3g} "
                     f"times its first second's ({d['measure']})")
    if "margins" in r:
        lines.append("  time-domain margins beside the frozen-time minima "
                     f"({r['margins']['modes']} modes):")
        for row in r["margins"]["rows"]:
            bound = ">= " if row["at_least"] else ""
            where = ("" if row["starts_at_mach"] is None else
                     f", diverging from Mach {row['starts_at_mach']:.3f}")
            lines.append(f"    {row['margin']:<24} in time {bound}{row['time_domain']:.4g}"
                         f"{where}; frozen minimum {row['frozen_minimum']:.4g} at Mach "
                         f"{row['frozen_at_mach']:.3f}")
    if "flutter" in r:
        f = r["flutter"]
        if f["onset"] is None:
            lines.append("  no frozen-time onset of the open loop within the burn")
        else:
            lines.append(f"  first bending: frozen onset Mach {f['onset']:.4f}; amplitude "
                         f"x e at Mach {f['e_fold_mach']:.4f} in time, "
                         f"{f['predicted_mach']:.4f} by the frozen rates")
    for key in ("plot", "csv"):
        if r.get(key):
            lines.append(f"  {key}: {r[key]}")
    return "\n".join(lines)
