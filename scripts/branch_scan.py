"""Where does a second bending branch go unstable first? A scan of the built-in vehicle
(docs/reliability.md, "Each branch its own limit state").

Prints, per input point, each of bending modes 1-3's own onset Mach ("-": stable to
the sweep's end; the closed loop: its branches 1-6 by modulus at the start): every
corner of the default campaign's inputs at 3.5 standard deviations, the chamber
pressure and stiffness pushed far beyond them, each stage's stiffness alone, the
damping, and the aerodynamic scales from 0 to 3; then the closed loop of the built-in
controlled vehicle at large normal force, and over its rate gyro station and actuator
bandwidth (the two-region campaign's map). ``--json``: the rows as JSON.
"""

import argparse
import copy
import itertools
import json

import numpy as np

from fem.flight.ascent.parameters import NAMES, Parameters
from fem.flight.ascent.variants import Variants
from fem.flight.definition.spec import default_controlled_spec, default_vehicle_spec
from fem.flight.definition.vehicle import Vehicle
from fem.flight.search.onset import onset_mach
from workflows.campaigns.config import default_campaign


def rows_of(label: str, vehicle: Vehicle, points: list[dict], branches: int = 3
            ) -> list[dict]:
    """Each point's branches' onsets (``None``: stable to the sweep's end)."""
    paths = sorted({k for pt in points for k in pt if k not in NAMES})
    p = Parameters(**{n: np.array([pt.get(n, np.nan) for pt in points]) for n in NAMES
                      if any(n in pt for pt in points)},
                   variants=Variants(values={k: np.array([pt[k] for pt in points])
                                             for k in paths}) if paths else None)
    o = onset_mach(vehicle, p, branches=branches)
    return [{"scan": label, **pt, "status": str(o.status[i]),
             "branches": [None if o.branch_censored[i, k] else float(o.branch_mach[i, k])
                          for k in range(branches)]} for i, pt in enumerate(points)]


def scan() -> list[dict]:
    config = default_campaign()
    space = config.space
    u = np.array(list(itertools.product([-3.5, 3.5], repeat=space.dimension)))
    x = space.from_standard_normal(u)
    corners = [dict(zip(space.names, map(float, row), strict=True)) for row in x]
    spec = default_vehicle_spec()
    vehicle = Vehicle(spec)
    out = rows_of("campaign corners", vehicle, corners)
    pushed = [{"chamber_pressure": pc, "stiffness_scale": s}
              for pc, s in itertools.product([7e6, 14e6, 28e6, 56e6], [1.0, 0.5, 0.25])]
    out += rows_of("pressure and stiffness", vehicle, pushed)
    aero = [{"normal_force_scale": a + 1e-9, "nose_drag_scale": b + 1e-9,
             "friction_scale": c + 1e-9, "chamber_pressure": pc}
            for a, b, c, pc in itertools.product([0.0, 3.0], [0.0, 3.0], [0.0, 3.0],
                                                 [7e6, 20e6])]
    out += rows_of("aerodynamic scales", vehicle, aero)
    data = spec.model_dump(mode="json")
    for s1, s2, damping in [(0.3, 1, 0.05), (1, 0.3, 0.05), (3, 1, 0.05), (1, 3, 0.05),
                            (1, 1, 0.01), (1, 1, 0.3)]:
        moved = copy.deepcopy(data)
        for segment in moved["segments"]:
            segment["E_over_rho"] *= {"stage 1": s1, "stage 2": s2}.get(segment["name"], 1)
        moved["damping"]["energy_loss_per_cycle"] = damping
        label = f"stage stiffness x{s1}, x{s2}; damping {damping}"
        out += rows_of(label, Vehicle(type(spec).model_validate(moved)),
                       [{"chamber_pressure": 7e6}, {"chamber_pressure": 28e6}])
    loop = [{"stiffness_scale": s, "normal_force_scale": a}
            for s, a in itertools.product([0.3, 0.5, 0.7], [1.0, 2.5, 4.0, 6.0])]
    # the closed loop numbers its branches by modulus at the start, the loop's own poles
    # among them: six, to see past the rigid-body and actuator pairs
    controlled = Vehicle(default_controlled_spec())
    out += rows_of("closed loop (default-controlled)", controlled, loop, branches=6)
    # the two-region campaign's map (benchmarks/two-region.yaml): the gyro aft fails
    # through the bending branch, a slow actuator through the rigid-body loop
    out += rows_of("closed loop: gyro station, actuator", controlled,
                   [{"control/rate_gyro": g, "control/actuator/omega": w}
                    for g, w in itertools.product([14.0, 18.0, 20.0, 21.0, 22.0],
                                                  [12.0, 15.0, 20.0, 40.0, 70.0])],
                   branches=6)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    rows = scan()
    if args.json:
        print(json.dumps(rows, indent=1))
        return
    for r in rows:
        inputs = ", ".join(f"{k}={v:.4g}" for k, v in r.items()
                           if k not in ("scan", "status", "branches"))
        onsets = "  ".join("-" if m is None else f"{m:.3f}" for m in r["branches"])
        first = [m if m is not None else np.inf for m in r["branches"]]
        print(f"{r['scan']:<40} {inputs:<90} {onsets:<22} first: mode {int(np.argmin(first)) + 1}"
              if any(m is not None for m in r["branches"]) else
              f"{r['scan']:<40} {inputs:<90} {onsets:<22} stable")


if __name__ == "__main__":
    main()
