"""The paper's section 5 analyses of one vehicle: Mach sweep, thrust sweep, term sizes.

* :func:`mach_sweep`: eigenvalues along the trajectory at maximum thrust (Figures
  8-9), branches tracked, unstable intervals, the elastic and rigid-body onsets.
* :func:`thrust_sweep`: eigenvalues against non-dimensional thrust at a fixed speed,
  with or without the velocity-induced curvature terms (Figures 6-7).
* :func:`term_table`: non-dimensional first entries of every matrix term for an
  element of the first stage (Table 3, eq 61).
"""

from dataclasses import dataclass

import numpy as np
import torch

from fem.assembly import DTYPE, Loads, Properties, element_matrices, element_system
from fem.eigen import eigenvalues
from fem.flight import flight_system, mass_ahead, trajectories
from fem.onset import Onset, onset_mach
from fem.parameters import Parameters
from fem.stability import Sweep, critical_parameter, track
from fem.terms import ALL_TERMS, TERMS
from fem.trajectory import PressureProfile, constant_pressure
from fem.vehicle import Vehicle

VELOCITY_TERMS = ("K_I", "K_A", "K_a1", "K_a2", "C_1", "C_2")


@dataclass(frozen=True)
class MachSweep:
    sweep: Sweep
    onset: Onset
    burnout_mach: float

    def branches(self, count: int = 6) -> list[int]:
        """Columns of the rigid branches and of the ``count`` lowest elastic modes, one
        column per conjugate pair (the one with ``omega >= 0`` at the start)."""
        s = self.sweep
        start = s.values[0]
        rigid = [j for j in np.flatnonzero(s.rigid) if start[j].imag >= 0]
        elastic = [j for j in np.flatnonzero(~s.rigid) if start[j].imag >= 0
                   and 1 <= s.mode[j] <= count]
        return rigid + sorted(elastic, key=lambda j: s.mode[j])

    def as_dict(self, count: int = 6) -> dict:
        s, o = self.sweep, self.onset.as_dict()
        branches = []
        for j in self.branches(count):
            branches.append({"branch": int(s.mode[j]), "kind": "rigid" if s.rigid[j] else "elastic",
                             "intervals": [{"start": a, "end": b, "type": t}
                                           for a, b, t in s.intervals(j)]})
        return {
            "onset": {"mach": o["mach"], "type": o["type"] or None,
                      "branch": o["branch"] if o["branch"] >= 0 else None,
                      "frequency": None if o["censored"] else o["frequency"],
                      "censored": o["censored"]},
            "rigid_onset": {"mach": o["rigid_mach"], "type": o["rigid_type"] or None},
            "mach_range": [float(s.params[0]), float(s.params[-1])],
            "burnout_mach": self.burnout_mach,
            "omega1": s.omega1,
            "branches": branches,
        }


def mach_sweep(vehicle: Vehicle, params: Parameters | None = None, *, mach_min: float = 0.05,
               mach_max: float = 2.8, n_points: int = 111, method: str = "full",
               profile: PressureProfile = constant_pressure) -> MachSweep:
    """Tracked eigenvalues of one vehicle along its trajectory, and its onsets."""
    p = (params or Parameters()).resolved(vehicle.chamber_pressure).take([0])
    traj = trajectories(vehicle, p, profile=profile)
    end = float(min(mach_max, traj.burnout_mach[0]))

    def evaluate(mach: np.ndarray) -> np.ndarray:
        batch = flight_system(vehicle, p, np.asarray(mach), traj)
        return eigenvalues(batch.system.matrices()).numpy()

    sweep = track(evaluate, np.linspace(mach_min, end, n_points), n_rigid=vehicle.mesh.n_rigid,
                  watch=24)
    onset = onset_mach(vehicle, p, mach_min=mach_min, mach_max=mach_max, method=method,
                       profile=profile)
    return MachSweep(sweep, onset, float(traj.burnout_mach[0]))


@dataclass(frozen=True)
class ThrustSweep:
    q_over_pi2: np.ndarray
    sweep: Sweep  # eigenvalues non-dimensional
    critical: float | None  # Q/pi^2 of the first elastic instability (None: censored)
    critical_type: str | None
    velocity_terms: bool


def thrust_sweep(vehicle: Vehicle, speed: float, q_range: tuple[float, float] = (0.0, 12.0), *,
                 velocity_terms: bool = True, n_points: int = 61,
                 stiffness_scale: float = 1.0) -> ThrustSweep:
    """Eigenvalues against ``Q/pi^2`` (``Q = f_t l^2 / EI`` of the stage) at speed ``speed``.

    As the paper's section 5.2: lift-off mass held constant, aerodynamics off,
    ``cdot = f_t / M``, inertia relief ``P(x) = f_t m(x) / M`` with ``m(x)`` the mass
    ahead of ``x``; eigenvalues non-dimensional, ``lambda (rhoA l^4 / EI)^(1/2)`` of the
    stage (nominal ``EI``; ``stiffness_scale`` scales the vehicle's, not the reference).
    """
    mesh = vehicle.mesh
    EI, rhoA = mesh.element_values("EI")[-1], vehicle.rhoA0[-1]
    length = mesh.length
    scale = float(np.sqrt(rhoA * length**4 / EI))
    share = mass_ahead(mesh, vehicle.rhoA0, mesh.x_quad) / vehicle.mass
    terms = [t for t in ALL_TERMS if t not in ("K_AR", "C_AR", "C_rho", "K_nc2")
             and (velocity_terms or t not in VELOCITY_TERMS)]

    def evaluate(q: np.ndarray) -> np.ndarray:
        f_t = torch.as_tensor(np.asarray(q) * np.pi**2 * EI / length**2, dtype=DTYPE)
        loads = Loads(speed=speed, acceleration=f_t / vehicle.mass, thrust=f_t,
                      axial_force=f_t[:, None, None] * torch.as_tensor(share)[None])
        base = Properties.of_mesh(mesh, f_t.numel())
        props = Properties(base.EI * stiffness_scale, base.rhoA, base.rhoI)
        system = element_system(mesh, props, loads, terms=terms, zeta=vehicle.zeta,
                                omega1=vehicle.omega1 * np.sqrt(stiffness_scale))
        return eigenvalues(system.matrices()).numpy() * scale

    grid = np.linspace(*q_range, n_points)
    sweep = track(evaluate, grid, n_rigid=mesh.n_rigid, watch=24)
    crit, _ = critical_parameter(evaluate, *q_range, n_rigid=mesh.n_rigid, n_grid=n_points,
                                 watch=24)
    return ThrustSweep(sweep.params, sweep, None if crit.censored else crit.value,
                       crit.type, velocity_terms)


def term_table(vehicle: Vehicle, mach: float, params: Parameters | None = None) -> list[dict]:
    """Non-dimensional first entries of each term (eq 61) for the first stage-1 element.

    ``K`` entries are divided by ``rhoA c_0^2 / l``, ``C`` entries by ``rhoA c_0``, ``M``
    entries by ``rhoA l``; rows name the term, the 1-based local entry and its value,
    with the sign with which the term enters its matrix.
    """
    from fem.atmosphere import SEA_LEVEL_SPEED_OF_SOUND as c0

    p = (params or Parameters()).resolved(vehicle.chamber_pressure)
    traj = trajectories(vehicle, p)
    batch = flight_system(vehicle, p, np.array([mach]), traj)
    element = int(np.flatnonzero(vehicle.burning)[0])
    rhoA, length = vehicle.rhoA0[element], vehicle.mesh.length
    divisors = {"M": rhoA * length, "C": rhoA * c0, "K": rhoA * c0**2 / length}
    rows = []
    for name in TERMS:
        matrix = TERMS[name].matrix
        E = element_matrices(vehicle.mesh, batch.props, batch.loads, [name])[matrix][0, element]
        rows.append(_first_entry(name, E.numpy(), divisors[matrix], "first stage-1 element"))
    rows.append({"term": "K_nc1", "element": "tail element", "entry": [3, 4],
                 "value": float(batch.loads.thrust[0]) / float(divisors["K"])})
    return rows


def _first_entry(name: str, E: np.ndarray, divisor: float, where: str) -> dict:
    """The first entry (row-major) that is non-zero beyond round-off, as in Table 3."""
    flat = np.abs(E).reshape(-1)
    nonzero = np.flatnonzero(flat > 1e-12 * max(flat.max(), 1e-300))
    index = int(nonzero[0]) if nonzero.size else 0
    i, j = divmod(index, E.shape[1])
    return {"term": name, "element": where, "entry": [i + 1, j + 1],
            "value": float(E[i, j]) / float(divisor)}


def mode_shape(vehicle: Vehicle, params: Parameters | None, mach: float, frequency: float
               ) -> tuple[np.ndarray, np.ndarray, complex]:
    """The elastic mode nearest ``i frequency`` at Mach ``mach``: node positions (`n_nodes`),
    the transverse displacement ``w`` at the nodes (complex, `n_nodes`, largest
    modulus 1, phase of the largest entry 0) and the eigenvalue."""
    from fem.stability import rigid_mask

    p = (params or Parameters()).resolved(vehicle.chamber_pressure).take([0])
    traj = trajectories(vehicle, p)
    batch = flight_system(vehicle, p, np.array([mach]), traj)
    values, vectors = eigenvalues(batch.system.matrices(), vectors=True)
    values, vectors = values[0].numpy(), vectors[0].numpy()
    elastic = ~rigid_mask(values, vehicle.mesh.n_rigid) & (values.imag > 0)
    j = np.flatnonzero(elastic)[np.argmin(np.abs(values[elastic] - 1j * frequency))]
    w = np.zeros(vehicle.mesh.n_dof_full, dtype=complex)
    w[vehicle.mesh.free] = vectors[: vehicle.mesh.ndof, j]
    nodal = w[0 : 2 * (vehicle.mesh.n_elem + 1) : 2]
    nodal = nodal / nodal[np.argmax(np.abs(nodal))]
    return vehicle.mesh.x_nodes, nodal, complex(values[j])
