"""The flight's matrices along time: each sample's Mach number at each time of the
burn, the closed (or open) loop's state matrix at node times, and the rows that read
its outputs and the columns its inputs enter by, interpolated linearly between nodes.

The matrices are the frozen-time analysis' own (:class:`fem.flight.search.solver.
Solver`: the reduced route's shared modal basis, or the full model's dofs; the tanks'
slosh coordinates; the control block's states, its delay as its Pade approximant), at
the Mach number each sample has reached at that time (its trajectory's ``t(M)``
inverted). Between nodes the flight changes smoothly (mass, thrust, dynamic pressure
over seconds), so the nodes are far fewer than the integrator's steps; halving their
spacing is the check (tests/fem/test_transient.py).

Shapes: `J` nodes, `B` samples, `N` states (`n` structural coordinates first, their
rates next, the block's states last); node arrays `J x B x ...`.
"""

from dataclasses import dataclass, field

import numpy as np
import torch
from scipy.integrate import cumulative_trapezoid

from fem.eigen import state_matrix
from fem.feedback import closed_loop
from fem.flight.ascent.parameters import Parameters
from fem.flight.ascent.states import trajectories
from fem.flight.ascent.variants import with_vehicles
from fem.flight.definition.atmosphere import SEA_LEVEL_SPEED_OF_SOUND
from fem.flight.definition.vehicle import Vehicle
from fem.flight.loop.control import assemble
from fem.flight.loop.responses import command_column
from fem.flight.search.solver import Solver
from fem.matrices import DTYPE
from fem.modes import cholesky
from lvstab.errors import InputError

MACH_FLOOR = 1e-3  # the matrices of lift-off are read at this Mach number (no 0/0)
FINE = 1201  # speeds of the samples' shared t(M) table
CHUNK = 32  # samples whose matrices are formed together


@dataclass
class Schedule:
    """A batch's matrices at the node times ``nodes`` (s): ``A`` (`J x B x N x N`), the
    Mach number, altitude (m), speed (m/s) and distance flown (m) of each sample
    (`B x J`), the input ``columns`` (name -> `J x B x N`: ``command`` the attitude
    command's, per rad; ``gust`` a lateral wind's, per m/s) and the output ``rows``
    (name -> `J x B x N`), ``n`` the structural coordinates, ``closed`` whether the loop
    is closed, ``kinds`` each structural coordinate's kind."""

    nodes: np.ndarray
    A: torch.Tensor
    mach: np.ndarray
    altitude: np.ndarray
    speed: np.ndarray
    distance: np.ndarray
    n: int
    closed: bool
    columns: dict = field(default_factory=dict)
    rows: dict = field(default_factory=dict)
    kinds: tuple = ()
    phi: torch.Tensor | None = None  # J x B x n: the rigid pitch's coordinates (closed)
    method: str = "reduced"  # the structure's route: reduced (modes) or full (the mesh)

    @property
    def size(self) -> int:
        """``N``: the state's length."""
        return int(self.A.shape[-1])

    def _where(self, s: float) -> tuple[int, float]:
        """The node interval holding ``s`` and the weight of its right end (the nodes
        are uniform)."""
        first, step = float(self.nodes[0]), float(self.nodes[1] - self.nodes[0])
        u = (s - first) / step
        j = min(max(int(u), 0), self.nodes.size - 2)
        return j, min(max(u - j, 0.0), 1.0)

    def interpolate(self, values: torch.Tensor, s: float) -> torch.Tensor:
        """``values`` (`J x ...`) at time ``s``, linear between the nodes."""
        j, w = self._where(s)
        return (1.0 - w) * values[j] + w * values[j + 1]

    def matrix(self, s: float) -> torch.Tensor:
        """The state matrices at time ``s`` (`B x N x N`)."""
        return self.interpolate(self.A, s)

    def at_nodes(self, values: np.ndarray, t: np.ndarray) -> np.ndarray:
        """A node array (`B x J`) at times ``t`` (`B x T`)."""
        return np.stack([np.interp(t, self.nodes, v) for v in values])


def schedule(vehicle: Vehicle, params: Parameters, start: float, end: float, *,
             node_step: float = 0.02, method: str = "reduced", k: int = 6,
             loop: bool | None = None, stations: tuple = ()) -> Schedule:
    """The matrices of the samples of ``params`` from time ``start`` to ``end`` (s from
    lift-off, within every sample's burn) at nodes at most ``node_step`` apart; the
    loop closed when the vehicle has a control block (``loop`` False: open); the
    bending moment read at ``stations`` (m from the nose)."""
    closed = vehicle.spec.control is not None if loop is None else loop
    if closed and vehicle.spec.control is None:
        raise InputError("vehicle: the vehicle file has no control block to close")
    p = with_vehicles(vehicle, params)
    length = float(vehicle.mesh.length)
    for x in stations:
        if not 0.0 <= x <= length:
            raise InputError(f"--stations: {x:g} m is off the vehicle (expected 0..{length:g} "
                             "m from the nose)")
    traj = trajectories(vehicle, p)
    burn = float(np.min(traj.burnout_time))
    if not 0.0 <= start < end <= burn * (1 + 1e-12):
        raise InputError(f"--window: {start:g}..{end:g} s is outside the burn (expected "
                         f"0 <= start < end <= {burn:.4f} s, the earliest burnout)")
    B = p.size
    # each sample's t(M), altitude and path on one shared grid of speeds to the last
    # burnout (one evaluation of the trajectories' dense output for all samples)
    speed = np.linspace(MACH_FLOOR * SEA_LEVEL_SPEED_OF_SOUND, float(np.max(
        traj.burnout_speed)), FINE)
    flown = traj.along(speed)
    burning = speed[None] <= traj.burnout_speed[:, None]
    J = max(2, int(np.ceil((end - start) / node_step - 1e-9)) + 1)
    nodes = np.linspace(start, end, J)

    def at_nodes(values: np.ndarray) -> np.ndarray:
        return np.stack([np.interp(nodes, flown["time"][i, burning[i]], values[i, burning[i]])
                         for i in range(B)])

    mach = np.maximum(at_nodes(flown["mach"]), MACH_FLOOR)
    altitude = at_nodes(flown["altitude"])
    speeds = at_nodes(np.broadcast_to(speed, (B, speed.size)))
    path = cumulative_trapezoid(np.broadcast_to(speed, (B, speed.size)), flown["time"],
                                axis=1, initial=0)  # the path flown from the grid's first speed (m)
    distance = at_nodes(path)
    solver = Solver(vehicle, method, k, fleet=p.fleet, loop=closed)
    out = Schedule(nodes, None, mach, altitude, speeds, distance, 0, closed, method=method)
    pieces = []
    for first in range(0, B, CHUNK):  # the trajectories' dense output costs n x states:
        rows = np.arange(first, min(B, first + CHUNK))  # chunks keep it linear in B
        part = p.take(rows)
        flights = traj if rows.size == B else trajectories(vehicle, part)
        pieces.append(_matrices(vehicle, solver, part, flights, mach[rows], stations, closed))
    out.n, out.kinds = pieces[0]["n"], pieces[0]["kinds"]
    out.A = torch.cat([q["A"] for q in pieces], dim=1)
    out.phi = None if pieces[0]["phi"] is None else torch.cat([q["phi"] for q in pieces], 1)
    out.columns = {key: torch.cat([q["columns"][key] for q in pieces], dim=1)
                   for key in pieces[0]["columns"]}
    out.rows = {key: torch.cat([q["rows"][key] for q in pieces], dim=1)
                for key in pieces[0]["rows"]}
    return out


def _matrices(vehicle: Vehicle, solver: Solver, p: Parameters, traj, mach: np.ndarray,
              stations: tuple, closed: bool) -> dict:
    """One chunk's node arrays (`J x b x ...`): ``A``, the input ``columns``, the output
    ``rows``, the rigid pitch ``phi`` (closed loop), ``n`` and the coordinates' ``kinds``."""
    B, J = mach.shape
    rows = np.repeat(np.arange(B), J)
    flat = mach.reshape(-1)
    if closed:
        m, readings, law, state = solver.plant(p, traj, rows, flat)
    else:
        m, _, state = solver.open_loop(p, traj, rows, flat)
    basis = None if solver.method == "full" else solver.flight.basis(solver.flight.sets(state))
    n = m.M.shape[-1]
    out = {"n": n, "kinds": (), "phi": None, "rows": {}, "columns": {}}
    if closed:
        fb = assemble(law, m, readings).feedback()
        A = closed_loop(m, fb)
        out["kinds"] = readings.coordinates or ()
        out.update(_loop_rows(m, readings, fb, B, J))
    else:
        A = state_matrix(m)
    N = A.shape[-1]
    gust = _gust_force(solver, p, traj, rows, flat, m, vehicle, basis, n)
    column = torch.zeros(B * J, N, dtype=DTYPE)
    column[:, n : 2 * n] = torch.cholesky_solve(gust[..., None], cholesky(m.M))[..., 0]
    out["columns"]["gust"] = _nodes_first(column, B, J)
    for x in stations:
        moment = torch.zeros(B * J, N, dtype=DTYPE)
        moment[:, :n] = _moment_row(vehicle, p, basis, x, n, rows)
        out["rows"][f"moment@{x:g}"] = _nodes_first(moment, B, J)
    out["A"] = _nodes_first(A, B, J)
    return out


def _nodes_first(values: torch.Tensor, B: int, J: int) -> torch.Tensor:
    """`B J x ...` (sample-major) as `J x B x ...`."""
    return values.reshape(B, J, *values.shape[1:]).transpose(0, 1).contiguous()


def _loop_rows(m, readings, fb, B: int, J: int) -> dict:
    """The closed loop's output ``rows`` (the rigid attitude, rate and lateral velocity
    about the centre of mass, the two sensors' readings, the gimbal angle), the
    command's ``columns`` and the rigid pitch ``phi``, each `J x B x ...`."""
    batch, n = m.M.shape[0], m.M.shape[-1]
    N = 2 * n + fb.n_z
    out = {"rows": {}, "columns": {}}

    def row(q=None, v=None, z=None) -> torch.Tensor:
        r = torch.zeros(batch, N, dtype=DTYPE)
        if q is not None:
            r[:, :n] = q
        if v is not None:
            r[:, n : 2 * n] = v
        if z is not None:
            r[:, 2 * n :] = z
        return _nodes_first(r, B, J)

    phi = readings.phi
    out["phi"] = _nodes_first(phi, B, J)
    Mphi = (m.M @ phi[..., None])[..., 0]
    pitch = Mphi / (phi * Mphi).sum(1, keepdim=True)  # theta = phi^T M q / phi^T M phi
    out["rows"]["attitude"] = row(q=pitch)
    out["rows"]["rate"] = row(v=pitch)
    trans = readings.trans
    Mt = (m.M @ trans[..., None])[..., 0]
    # the rigid translation's rate (m/s along +w): t^T M q' / t^T M t
    out["rows"]["lateral_velocity"] = row(v=Mt / (trans * Mt).sum(1, keepdim=True))
    out["rows"]["attitude_sensor"] = row(q=fb.S_q[:, 0])
    out["rows"]["rate_gyro"] = row(v=fb.S_v[:, 1])
    # the gimbal angle: u_0 = C_0 z + D_0 (S_q q + S_v q')
    out["rows"]["gimbal"] = row(q=(fb.D[:, 0:1] @ fb.S_q)[:, 0], v=(fb.D[:, 0:1] @ fb.S_v)[:, 0],
                             z=fb.C[:, 0])
    out["columns"]["command"] = _nodes_first(command_column(m, fb), B, J)
    return out


def _gust_force(solver: Solver, p: Parameters, traj, rows, mach, m, vehicle: Vehicle,
                basis, n: int) -> torch.Tensor:
    """The generalised force of a unit lateral wind (1 m/s along ``+w``) at each state
    (`B J x n`). The normal force acts on the local angle of the flow, in which the
    lateral velocity enters relative to the air, ``(w_t - w_g) / c``: so the wind's
    force is the aerodynamic damping's part ``C_AR`` applied to the uniform
    translation times ``w_g``, ``C_AR 1 w_g``; the slosh coordinates get none."""
    translation = np.zeros(vehicle.mesh.n_dof_full)
    translation[: 2 * (vehicle.mesh.n_elem + 1) : 2] = 1.0
    e = torch.as_tensor(translation[vehicle.mesh.free], dtype=DTYPE)
    if solver.method == "full":
        from fem.flight.ascent.states import flight_system
        from fem.terms import ALL_TERMS

        only = tuple(t for t in ALL_TERMS if t == "C_AR")
        batch = flight_system(vehicle, p, mach[:, None], traj, rows=rows, terms=only)
        C = batch.system.matrices().C
        force = (C @ e[:, None])[..., 0]
    else:
        _, w, sets = solver._weights(p, traj, rows, mach)
        C = solver.flight.part("C_AR", w, sets)
        Phi = solver.flight.basis(sets)
        Phi = Phi if Phi.ndim == 3 else Phi[None].expand(C.shape[0], -1, -1)
        rigid = Phi[:, :, :2]  # the uniform translation in the two rigid modes' span
        a = torch.linalg.solve(rigid.transpose(1, 2) @ rigid,
                               rigid.transpose(1, 2) @ e[None, :, None])[..., 0]
        force = (C[:, :, :2] @ a[..., None])[..., 0]
    out = torch.zeros(force.shape[0], n, dtype=DTYPE)
    out[:, : force.shape[1]] = force
    return out


def _moment_row(vehicle: Vehicle, p: Parameters, basis, x: float, n: int,
                rows: np.ndarray) -> torch.Tensor:
    """The bending moment ``EI w''`` at station ``x`` per coordinate (`B J x n`): the
    element's ``EI`` (times the sample's stiffness scale) and the mesh's curvature
    reader, in the basis' coordinates (the slosh coordinates none)."""
    mesh = vehicle.mesh
    reader = torch.as_tensor(mesh.readers(np.array([x]), 2)[0], dtype=DTYPE)
    e = int(np.clip(np.searchsorted(mesh.x_nodes, x, side="left") - 1, 0, mesh.n_elem - 1))
    EI = float(mesh.element_values("EI")[e])
    scale = torch.as_tensor(np.asarray(p.stiffness_scale, dtype=float)[rows], dtype=DTYPE)
    if basis is None:
        per = reader[None].expand(rows.size, -1)
    elif basis.ndim == 2:
        per = (reader @ basis)[None].expand(rows.size, -1)
    else:
        per = (reader[None, None] @ basis)[:, 0]
    out = torch.zeros(rows.size, n, dtype=DTYPE)
    out[:, : per.shape[1]] = per * (EI * scale)[:, None]
    return out
