"""A segment vehicle's own data book (``lvstab vehicle databook``): at flight states
of its trajectory, the rigid-body coefficients and the bending modes the way a
flight-control data book holds them, in lvstab's conventions and SI units.

At each state the loop's plant on the reduced route (:meth:`fem.flight.search.solver.Solver.
open_loop`, the control block's :meth:`fem.flight.loop.control.Loop.readings`) is split into
the rigid body and the elastic modes: ``mu_alpha = -k / J``, ``mu_c = g / J`` from the
rigid pitch's projections (``J = phi^T M phi``, ``k = phi^T K phi``, ``g = -phi^T b``),
and the modes of the symmetric part of ``K`` on the mass-orthogonal complement of the
rigid motions (each with ``zeta = v^T C v / (2 omega)``, its gimbal displacement ``v^T
b / T_c`` scaled to 1, the generalised mass that scaling gives and the slopes at the
sensors). Where the state's matrices are those of a free beam with proportional
damping (the terms ``M_T, M_R, K_E, C_s``) that split is exact, and the book read back
gives the loop of the reduced route within its modal truncation; every other term
(thrust, aerodynamics, the velocity terms) couples the rigid body and the modes or
makes ``K`` non-symmetric, which a data book cannot hold (docs/validation.md measures
what that costs the margins)."""

import numpy as np
import scipy.linalg

from fem.flight.ascent.parameters import Parameters
from fem.flight.ascent.states import trajectories
from fem.flight.definition.vehicle import Vehicle
from fem.flight.search.solver import MODES, Solver
from fem.terms import ALL_TERMS
from lvstab.errors import InputError

STATIONS = ("attitude_sensor", "rate_gyro")


def databook_of(vehicle: Vehicle, params: Parameters | None = None, *,
                mach_min: float = 0.05, mach_max: float = 2.8, points: int = 5,
                modes: int = 4, k: int = MODES, terms=ALL_TERMS) -> dict:
    """The vehicle's data book (a dict :func:`fem.flight.databook.spec.databook_spec`
    validates) at ``points`` flight states from ``mach_min`` to ``mach_max`` or burnout
    (by time, with their Mach and dynamic pressure), with the first ``modes`` bending
    modes."""
    from fem.flight.loop.control import centre_of_mass
    from fem.flight.studies.margin_studies import mach_grid

    c = vehicle.spec.control
    if c is None:
        raise InputError("--vehicle: the vehicle file has no control block (docs/control.md)")
    if vehicle.tanks:  # their slosh as a book's pendulums: not derived yet
        raise InputError("--vehicle: a vehicle with tanks has no data book yet (its slosh "
                         "masses as the book's pendulums are not derived)")
    if c.engine.mass > 0 or c.engine.inertia > 0:
        raise InputError("control.engine: a data book carries no nozzle inertia (the tail-"
                         "wags-dog force); export a vehicle with engine mass and inertia 0")
    if c.gains != "scheduled" and c.gains.mach is not None:
        raise InputError("control.gains: a data book takes constant or scheduled gains, "
                         "not tables against Mach")
    if not 1 <= modes <= k - 2:
        raise InputError(f"--modes: expected 1..{k - 2} (the reduced basis' elastic modes)")
    p = (params or Parameters()).resolved(vehicle.chamber_pressure).take([0])
    traj = trajectories(vehicle, p)
    mach = mach_grid(vehicle, p, mach_min, mach_max, points)[0]
    solver = Solver(vehicle, "reduced", k, terms, loop=True)
    rows = np.zeros(mach.size, dtype=int)
    m, basis, state = solver.open_loop(p, traj, rows, mach)
    law = solver.loop.law(state.fleet, np.arange(rows.size), mach)
    thrust = np.asarray(state.thrust, dtype=float).reshape(-1)
    r = solver.loop.readings(law, thrust, centre_of_mass(vehicle, state), basis)
    time = np.asarray(state.time, dtype=float).reshape(-1)
    q = np.asarray(state.dynamic_pressure, dtype=float).reshape(-1)
    flight_points = []
    for i in range(mach.size):
        point = {"time": float(time[i]), "mach": float(mach[i]),
                 "dynamic_pressure": float(q[i])}
        point.update(_point(m.M[i].numpy(), m.C[i].numpy(), m.K[i].numpy(),
                            r.G[i, :, 0].numpy(), r.sensors[i].numpy(), r.phi[i].numpy(),
                            r.trans[i].numpy(), float(thrust[i]), modes))
        flight_points.append(point)
    control = c.model_dump(mode="json", exclude={"gimbal_station", "attitude_sensor",
                                                 "rate_gyro", "engine"})
    control.update(attitude_sensor=STATIONS[0], rate_gyro=STATIONS[1])
    return {"kind": "databook", "name": f"{vehicle.spec.name}: its data book",
            "source": "lvstab vehicle databook (fem.flight.databook.export): the reduced "
                      f"route's {k} modes; terms {', '.join(terms)}",
            "units": "SI",
            "stations": {STATIONS[0]: float(law.attitude_sensor[0]),
                         STATIONS[1]: float(law.rate_gyro[0]), "gimbal": float(law.gimbal[0])},
            "flight_points": flight_points, "control": control}


def _point(M, C, K, b, sensors, phi, trans, thrust: float, modes: int) -> dict:
    """One flight point of the book from a state's reduced matrices (`n x n`), the gimbal
    force per unit angle ``b``, the sensors' readings (`2 x n`) and the rigid pitch and
    translation (module docstring)."""
    J = phi @ M @ phi
    rigid = np.stack([trans, phi], axis=1)
    E = scipy.linalg.null_space(rigid.T @ M)  # the rigid motions' M-orthogonal complement
    w2, V = scipy.linalg.eigh(E.T @ (0.5 * (K + K.T)) @ E, E.T @ M @ E)
    V = E @ V  # mass-orthonormal elastic shapes in the reduced coordinates
    out = {"mu_alpha": float(-(phi @ K @ phi) / J), "mu_c": float(-(phi @ b) / J),
           "thrust": thrust, "modes": []}
    for j in range(modes):
        v, omega = V[:, j], float(np.sqrt(max(w2[j], 0.0)))
        displacement = float(v @ b) / thrust
        scale = 1.0 / displacement if abs(displacement) > 1e-12 else 1.0
        out["modes"].append({
            "frequency": omega, "damping": float(v @ C @ v) / (2 * omega),
            "generalised_mass": scale**2,  # v^T M v = 1 before the scaling
            "gimbal_displacement": displacement * scale,
            "slopes": {name: float(-(sensors[i] @ v) * scale)
                       for i, name in enumerate(STATIONS)}})
    return out


def databook_rows(book: dict) -> list[dict]:
    """The book as one row per flight point and mode (``--csv``): the point's numbers,
    the mode's, its slope at each station as ``slope_<station>``."""
    rows = []
    for i, fp in enumerate(book["flight_points"]):
        point = {"point": i, **{k: v for k, v in fp.items() if k != "modes"}}
        for j, mode in enumerate(fp["modes"] or [{}]):
            row = {**point, "mode": j + 1 if mode else None}
            row.update({k: v for k, v in mode.items() if k != "slopes"})
            row.update({f"slope_{k}": v for k, v in mode.get("slopes", {}).items()})
            rows.append(row)
    return rows
