"""Make the figures of the analysis pages: python docs/figures.py [--out DIR].

Every figure in docs/ comes from this script, through the same library calls as the
command line; the tests run it.
"""

import argparse
import json
from pathlib import Path

from fem.sweep import mach_sweep, term_table, thrust_sweep
from fem.trajectory import tabulated_profile
from fem.vehicle import default_vehicle
from workflows.plots import root_locus, thrust_locus

PC_PROFILE = "0:1,0.5:1.2,1.0:1.5,3.0:1.5"


def main(out: Path, points: int = 111) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    vehicle = default_vehicle()
    sweep = mach_sweep(vehicle, n_points=points)
    root_locus(sweep, out / "mach-sweep.png", title=vehicle.spec.name)
    thrust = [thrust_sweep(vehicle, 500.0, velocity_terms=v) for v in (True, False)]
    thrust_locus(thrust, out / "thrust-sweep.png", speed=500.0)
    pairs = [tuple(float(x) for x in p.split(":")) for p in PC_PROFILE.split(",")]
    profile = tabulated_profile([m for m, _ in pairs], [r for _, r in pairs])
    varying = mach_sweep(vehicle, n_points=points, profile=profile)
    root_locus(varying, out / "pc-profile.png",
               title=f"chamber pressure ratio p_c(M)/p_c: {PC_PROFILE}")
    numbers = {"onset": sweep.as_dict()["onset"], "onset_pc_profile": varying.as_dict()["onset"],
               "thrust_critical": {"with": thrust[0].critical, "without": thrust[1].critical},
               "terms_mach_2_5": term_table(vehicle, 2.5)}
    (out / "numbers.json").write_text(json.dumps(numbers, indent=2) + "\n")
    return numbers


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "figures")
    args = parser.parse_args()
    print(json.dumps(main(args.out), indent=2))
