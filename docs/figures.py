"""Make the figures and numbers of the analysis pages: python docs/figures.py [--out DIR].

Every figure in docs/ comes from this script, through the same library calls as the
command line, and every number the pages quote is in the ``numbers.json`` it writes;
the tests run it and check that the pages quote what it computes.
"""

import argparse
import json
from pathlib import Path

import numpy as np

from fem.eigen import eigenvalues
from fem.flight.ascent.parameters import Parameters
from fem.flight.ascent.states import flight_system, trajectories
from fem.flight.ascent.trajectory import tabulated_profile
from fem.flight.definition.vehicle import default_vehicle
from fem.flight.studies.paper import comparison
from fem.flight.studies.sweep import mach_sweep, model_form_table, term_table, thrust_sweep
from fem.stability import rigid_mask
from fem.terms import ALL_TERMS
from workflows.reports.plots import root_locus, thrust_locus

PC_PROFILE = "0:1,0.5:1.2,1.0:1.5,3.0:1.5"
NARROW_PROFILE = "0:1,0.6:1,0.625:2.0,0.65:1"  # a spike narrower than the old 0.05 grid
LOW_MACH_OFF = {"all terms on": (), "aerodynamics off (K_AR, C_AR)": ("K_AR", "C_AR"),
                "C_1 off": ("C_1",), "K_a1 off": ("K_a1",), "C_1 and K_a1 off": ("C_1", "K_a1")}


def profile_of(text: str):
    pairs = [tuple(float(x) for x in p.split(":")) for p in text.split(",")]
    return tabulated_profile([m for m, _ in pairs], [r for _, r in pairs])


def rigid_growth_at(vehicle, mach: float) -> dict[str, float]:
    """The largest rigid-body growth rate (1/s) at ``mach`` with terms switched off."""
    p = Parameters().resolved(vehicle.chamber_pressure)
    traj = trajectories(vehicle, p)
    out = {}
    for label, off in LOW_MACH_OFF.items():
        terms = [t for t in ALL_TERMS if t not in off]
        values = eigenvalues(flight_system(vehicle, p, np.array([mach]), traj, terms=terms)
                             .system.matrices()).numpy()[0]
        out[label] = float(values[rigid_mask(values, vehicle.mesh.n_rigid)].real.max())
    return out


def main(out: Path, points: int = 111) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    vehicle = default_vehicle()
    sweep = mach_sweep(vehicle, n_points=points)
    root_locus(sweep, out / "mach-sweep.png", title=vehicle.spec.name)
    thrust = [thrust_sweep(vehicle, 500.0, velocity_terms=v) for v in (True, False)]
    thrust_locus(thrust, out / "thrust-sweep.png", speed=500.0)
    undamped = thrust_sweep(vehicle, 500.0, velocity_terms=False, damping=False)
    varying = mach_sweep(vehicle, n_points=points, profile=profile_of(PC_PROFILE))
    root_locus(varying, out / "pc-profile.png",
               title=f"chamber pressure ratio p_c(M)/p_c: {PC_PROFILE}")
    narrow = mach_sweep(vehicle, n_points=points, profile=profile_of(NARROW_PROFILE))
    terms_3 = term_table(vehicle, 3.0)
    numbers = {
        "onset": sweep.as_dict()["onset"], "onset_pc_profile": varying.as_dict()["onset"],
        "onset_narrow_profile": narrow.as_dict()["onset"],
        "thrust_critical": {"with": thrust[0].critical, "without": thrust[1].critical,
                            "without_undamped": undamped.critical},
        "terms_mach_2_5": term_table(vehicle, 2.5).rows,
        "terms_mach_3_0": terms_3.rows, "terms_mach_3_0_held": terms_3.held,
        "model_forms": [row.as_dict() for row in model_form_table(vehicle)],
        "rigid_growth_mach_0_05": rigid_growth_at(vehicle, 0.05),
        "paper": [row.as_dict() for row in comparison(vehicle)],
    }
    (out / "numbers.json").write_text(json.dumps(numbers, indent=2) + "\n")
    return numbers


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "figures")
    args = parser.parse_args()
    print(json.dumps(main(args.out), indent=2))
