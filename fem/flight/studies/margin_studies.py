"""The studies of ``lvstab margins``: one vehicle's margins along its trajectory with its
closed-loop onset, the sensor placement sweep, and the frequency-uncertainty rule."""

import itertools
import warnings

import numpy as np

from fem.flight.ascent.parameters import Parameters
from fem.flight.ascent.states import trajectories
from fem.flight.ascent.variants import Variants
from fem.flight.definition.vehicle import Vehicle
from fem.flight.loop.margins import bending_ratio
from fem.flight.loop.residues import N_BENDING
from fem.flight.loop.trajectory_margins import MARGINS, WORST, TrajectoryMargins, trajectory_margins
from fem.flight.search.onset import onset_mach
from fem.flight.search.solver import MODES, Solver
from lvstab.errors import InputError

#: the classical rule: the first bending frequency +-10 %, the higher ones +-20 %
FREQUENCY_RULE = (0.10, 0.20)


def mach_grid(vehicle: Vehicle, params: Parameters, mach_min: float, mach_max: float,
              points: int, trajectory=None) -> np.ndarray:
    """Each sample's `points` Mach numbers from ``mach_min`` to its end (``mach_max``
    or burnout): `n_samples x points`; ``trajectory``: the samples' own, if at hand."""
    traj = trajectories(vehicle, params) if trajectory is None else trajectory
    end = np.minimum(mach_max, traj.burnout_mach)
    if np.any(end <= mach_min):
        raise InputError(f"--mach: the vehicle burns out at Mach {float(end.min()):.3f}, "
                         f"before the range's start {mach_min}")
    return np.linspace(mach_min, end, points, axis=1)


def vehicle_margins(vehicle: Vehicle, params: Parameters | None = None, *,
                    mach_min: float = 0.05, mach_max: float = 2.8, points: int = 60,
                    method: str = "reduced", k: int = MODES) -> dict:
    """``lvstab margins --json`` of one vehicle: the margins at ``points`` flight states,
    their minima, the closed-loop rigid pair and the closed-loop onset."""
    if vehicle.spec.control is None:
        raise InputError("--vehicle: the vehicle file has no control block (docs/control.md)")
    p = (params or Parameters()).resolved(vehicle.chamber_pressure).take([0])
    solver = Solver(vehicle, method, k, loop=True)
    result = trajectory_margins(solver, p, mach_grid(vehicle, p, mach_min, mach_max, points))
    stable = result.closed_loop_stable[0]
    if not stable.any():
        raise InputError("control: the closed loop is unstable at every flight state; "
                         "check the gains, the gimbal and sensor stations")
    onset = onset_mach(vehicle, p, mach_min=mach_min, mach_max=mach_max, method=method, k=k,
                       loop=True).as_dict()
    return {"vehicle": vehicle.spec.name, "model": vehicle.model.name,
            **result.as_dict(0), "closed_loop_onset": onset}


def station_sweep(vehicle: Vehicle, which: str, stations: np.ndarray,
                  params: Parameters | None = None, *, mach_min: float = 0.05,
                  mach_max: float = 2.8, points: int = 30, method: str = "reduced",
                  k: int = MODES) -> dict:
    """Each bending mode's worst margin along the trajectory against the station of the
    ``rate_gyro`` or the ``attitude_sensor`` (`stations`), and where each mode's slope
    changes sign along the vehicle (at lift-off, at rest): the placement plot's data."""
    if which not in ("rate_gyro", "attitude_sensor"):
        raise InputError(f"--station-sweep: expected rate_gyro=A:B:N or "
                         f"attitude_sensor=A:B:N, got {which!r}")
    length = vehicle.mesh.length
    if np.any((stations < 0) | (stations > length * (1 + 1e-12))):
        raise InputError(f"--station-sweep: stations must lie on the vehicle, 0..{length:g} m")
    first = (params or Parameters()).resolved(vehicle.chamber_pressure).take([0])
    p = Parameters(**{k: float(v[0]) for k, v in first.as_dict().items()},
                   variants=Variants(values={f"control/{which}": np.asarray(stations, float)})
                   ).resolved(vehicle.chamber_pressure)
    solver = Solver(vehicle, method, k, loop=True)
    grid = mach_grid(vehicle, p, mach_min, mach_max, points)
    result = trajectory_margins(solver, p.with_fleet(_fleet(vehicle, p)), grid)
    worst = _worst_bending(result)
    return {"which": which, "stations": [float(x) for x in stations],
            "bending": [{"mode": j + 1, "margin": [None if not np.isfinite(v) else float(v)
                                                   for v in worst["margin"][:, j]],
                         "kind": list(worst["kind"][:, j]),
                         "meets": [bool(b) for b in worst["meets"][:, j]]}
                        for j in range(worst["margin"].shape[1])],
            "slope_sign_changes": slope_nodes(vehicle, N_BENDING),
            "closed_loop_stable": [bool(b) for b in result.closed_loop_stable.all(axis=1)],
            "requirements": result.requirements}


def _fleet(vehicle: Vehicle, p: Parameters):
    from fem.flight.ascent.variants import build_fleet

    fleet, invalid = build_fleet(vehicle, p.variants, p.size)
    bad = [m for m in invalid if m]
    if bad:
        raise InputError(bad[0])
    return fleet


def _worst_bending(result: TrajectoryMargins) -> dict:
    """Per sample and mode: the margin and kind at the state where it is nearest its
    requirement, and whether it meets it everywhere."""
    kind, margin = result.shaped("bending_kind"), result.shaped("bending_margin")
    ratio = bending_ratio(kind, margin, result.requirements)
    ratio = np.where(np.isfinite(ratio), ratio, -np.inf)  # no crossover: the worst
    j = np.argmin(ratio, axis=1)  # n x N_BENDING
    pick = lambda a: np.take_along_axis(a, j[:, None, :], axis=1)[:, 0]  # noqa: E731
    return {"margin": pick(margin), "kind": pick(kind), "meets": ratio.min(axis=1) >= 1}


def slope_nodes(vehicle: Vehicle, modes: int) -> list[dict]:
    """Where each of the first bending modes' slope ``w_x`` changes sign along the
    vehicle (the free vehicle at rest, lift-off mass; a sensor there reads no rate of
    that mode): ``[{"mode", "stations"}]``, m from the nose."""
    from fem.assembly import Properties
    from fem.eigen import ReducedBasis

    mesh = vehicle.mesh
    basis = ReducedBasis.of_beam(mesh, Properties.of_mesh(mesh), modes + 2)
    x = np.linspace(0.0, mesh.length, 801)
    slopes = np.stack([mesh.reader(float(s), 1) for s in x]) @ basis.Phi.numpy()[:, 2:]
    out = []
    for j in range(modes):
        f = slopes[:, j]
        cross = np.flatnonzero(np.sign(f[1:]) != np.sign(f[:-1]))
        stations = x[cross] - f[cross] * (x[cross + 1] - x[cross]) / (f[cross + 1] - f[cross])
        out.append({"mode": j + 1, "stations": [round(float(s), 4) for s in stations]})
    return out


def frequency_rule(vehicle: Vehicle, params: Parameters | None = None, *,
                   mach_min: float = 0.05, mach_max: float = 2.8, points: int = 60,
                   method: str = "reduced", k: int = MODES, rule=FREQUENCY_RULE) -> dict:
    """The margins at the worst corner of the frequency-uncertainty rule: every
    combination of the first bending frequency at ``1 +- rule[0]`` and the higher ones
    at ``1 +- rule[1]``; per margin and flight state the worst corner's value."""
    p = (params or Parameters()).resolved(vehicle.chamber_pressure).take([0])
    solver = Solver(vehicle, method, k, loop=True)
    grid = mach_grid(vehicle, p, mach_min, mach_max, points)
    results = [trajectory_margins(solver, p, grid, frequency_factors=np.broadcast_to(
        np.asarray(c), (points, N_BENDING))) for c in rule_corners(rule)]
    return rule_table(results, grid[0], rule)


def rule_corners(rule=FREQUENCY_RULE) -> list[tuple[float, ...]]:
    """Every corner of the rule: the first bending frequency's factor at ``1 +- rule[0]``,
    the higher ones' at ``1 +- rule[1]`` (`2^N_BENDING` tuples of `N_BENDING`)."""
    first, higher = rule
    return list(itertools.product((1 - first, 1 + first),
                                  *[(1 - higher, 1 + higher)] * (N_BENDING - 1)))


def rule_table(results: list[TrajectoryMargins], at: np.ndarray, rule, axis: str = "mach"
               ) -> dict:
    """Per margin and flight state the worst of the rule's corners (``results``, one
    sample each, at ``at``): the JSON of ``--frequency-rule``, whatever the plant."""
    first, higher = rule
    points = len(at)
    out: dict = {"rule": {"first": first, "higher": higher}, "corners": len(results),
                 axis: [float(x) for x in at]}
    for name in MARGINS:
        stack = np.stack([r.shaped(name)[0] for r in results])
        pick = np.nanmax if WORST[name] == "max" else np.nanmin
        with warnings.catch_warnings():  # a state with no such crossover at any corner
            warnings.simplefilter("ignore", RuntimeWarning)
            worst = pick(np.where(np.isfinite(stack), stack, np.nan), axis=0)
        out[name] = [None if not np.isfinite(v) else float(v) for v in worst]
    need = results[0].requirements
    bending = []
    for j in range(N_BENDING):
        margins = np.stack([r.shaped("bending_margin")[0][:, j] for r in results])
        kinds = np.stack([r.shaped("bending_kind")[0][:, j] for r in results])
        ratio = bending_ratio(kinds, margins, need)
        ratio = np.where(np.isfinite(ratio), ratio, -np.inf)  # no crossover: the worst
        c = np.argmin(ratio, axis=0)
        cols = np.arange(points)
        bending.append({"mode": j + 1,
                        "margin": [None if not np.isfinite(v) else float(v)
                                   for v in margins[c, cols]],
                        "kind": list(kinds[c, cols]),
                        "meets": bool(ratio.min() >= 1)})
    out["bending"] = bending
    out["meets"] = {
        "rigid_gain_low": all(v is None or v <= -need["rigid_gain_db"]
                              for v in out["rigid_gain_margin_low_db"]),
        "rigid_gain_high": all(v is None or v >= need["rigid_gain_db"]
                               for v in out["rigid_gain_margin_high_db"]),
        "rigid_phase": all(v is None or v >= need["rigid_phase_deg"]
                           for v in out["rigid_phase_margin_deg"]),
        **{f"bending_{b['mode']}": b["meets"] for b in bending}}
    return out


def max_q_mach(vehicle: Vehicle, p: Parameters) -> float:
    """The Mach number of the trajectory's maximum dynamic pressure (200 states)."""
    grid = mach_grid(vehicle, p, 0.05, 2.8, 200)
    state = trajectories(vehicle, p).at_mach(grid)
    return float(grid[0, int(np.argmax(state.dynamic_pressure[0]))])


def vehicle_locus(vehicle: Vehicle, params: Parameters | None, gains: np.ndarray, *,
                  mach: float | None = None, method: str = "reduced", k: int = MODES):
    """The root locus (:func:`fem.flight.loop.locus.root_locus`) of a controlled vehicle
    against ``gain_scale`` at Mach ``mach`` (default: maximum dynamic pressure); returns
    the locus and the Mach."""
    from fem.flight.loop.locus import root_locus

    if vehicle.spec.control is None:
        raise InputError("--vehicle: the vehicle file has no control block (docs/control.md)")
    p = (params or Parameters()).resolved(vehicle.chamber_pressure).take([0])
    solver = Solver(vehicle, method, k, loop=True)
    mach = max_q_mach(vehicle, p) if mach is None else float(mach)
    end = float(trajectories(vehicle, p).burnout_mach[0])
    if not 0 < mach <= end:
        raise InputError(f"--at: expected a Mach number in (0, {end:.3f}] (burnout), got {mach:g}")
    m, parts, state = solver.loop_parts(p, trajectories(vehicle, p), np.array([0]),
                                        np.array([mach]))
    law = solver.loop.law(state.fleet, np.array([0]), np.array([mach]))
    return root_locus(m, parts, gains, gain_scale=float(law.gain_scale[0]),
                      scale=vehicle.omega1), mach


def loop_response(vehicle: Vehicle, params: Parameters | None = None, *,
                  mach: float | None = None, omega: np.ndarray | None = None,
                  method: str = "reduced", k: int = MODES) -> dict:
    """The loop's frequency response ``L(i omega)`` at one flight state (default: the
    trajectory's maximum dynamic pressure) for the Nichols and Bode plots."""
    import torch

    from fem.flight.loop.residues import GRID, residues

    p = (params or Parameters()).resolved(vehicle.chamber_pressure).take([0])
    solver = Solver(vehicle, method, k, loop=True)
    if mach is None:
        mach = max_q_mach(vehicle, p)
    w = GRID if omega is None else np.asarray(omega, dtype=float)
    m, parts, _ = solver.loop_parts(p, trajectories(vehicle, p), np.array([0]),
                                    np.array([mach]))
    L = residues(m, parts).on_axis(torch.as_tensor(w, dtype=torch.float64)[None]).numpy()[0]
    return {"mach": float(mach), "omega": w, "L": L}
