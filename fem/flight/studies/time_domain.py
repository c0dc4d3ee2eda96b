"""The frozen-time margins checked in time: the time-domain gain and delay margins of a
controlled vehicle (:func:`fem.flight.transient.time_margins.time_margins`) beside the
frozen-time minima of the same model along the same trajectory
(:func:`fem.flight.studies.margin_studies.vehicle_margins`)."""

from fem.flight.definition.vehicle import Vehicle
from fem.flight.studies.margin_studies import vehicle_margins
from fem.flight.transient.divergence import GROWTH
from fem.flight.transient.time_margins import time_margins


def time_domain_check(vehicle: Vehicle, *, k: int = 6, points: int = 12, rounds: int = 2,
                      node_step: float = 0.02, dt: float | None = None,
                      frozen_points: int = 60) -> dict:
    """``time`` (the time-domain margins), ``frozen`` (the frozen-time minima with their
    Mach numbers) and ``rows``: each margin's pair, time against frozen."""
    timed = time_margins(vehicle, k=k, points=points, rounds=rounds, node_step=node_step,
                         dt=dt)
    frozen = vehicle_margins(vehicle, points=frozen_points, k=k)["minimum"]
    pairs = (("gain_high", "db", "rigid_gain_margin_high_db", "upper gain margin (dB)"),
             ("gain_low", "db", "rigid_gain_margin_low_db", "lower gain margin (dB)"),
             ("delay", "value", "delay_margin_s", "delay margin (s)"))
    rows = []
    for key, unit, name, label in pairs:
        f = frozen.get(name, {})
        rows.append({"margin": label, "time_domain": timed[key][unit],
                     "at_least": timed[key]["at_least"],
                     "starts_at_mach": timed[key]["mach"],
                     "frozen_minimum": f.get("value"), "frozen_at_mach": f.get("mach")})
    return {"time": timed, "frozen": {k_: v for k_, v in frozen.items()
                                      if k_ in {p[2] for p in pairs}},
            "rows": rows, "modes": k, "growth": GROWTH}
