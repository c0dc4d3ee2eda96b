"""The paper's section 5 analyses of one vehicle: Mach sweep, thrust sweep, term sizes.

* :func:`mach_sweep`: eigenvalues along the trajectory at maximum thrust (Figures
  8-9), branches tracked, unstable intervals, the elastic and rigid-body onsets.
* :func:`thrust_sweep`: eigenvalues against non-dimensional thrust at a fixed speed,
  with or without the velocity-induced curvature terms (Figures 6-7).
* :func:`term_table`: non-dimensional first entries of every matrix term for an
  element of the first stage (Table 3, eq 61).
"""

from dataclasses import dataclass, replace

import numpy as np
import torch

from fem.assembly import Loads, Properties, element_matrices, element_system
from fem.critical import critical_parameter
from fem.eigen import eigenvalues
from fem.flight.ascent.coefficients import TABLE, damping_frequency
from fem.flight.ascent.parameters import Parameters
from fem.flight.ascent.states import flight_system, mass_ahead, trajectories
from fem.flight.ascent.trajectory import PressureProfile, constant_pressure
from fem.flight.definition.model_form import PRESET_NAMES, VELOCITY_TERMS
from fem.flight.definition.vehicle import Vehicle
from fem.flight.search.onset import Onset, onset_mach
from fem.flight.search.solver import Solver
from fem.matrices import DTYPE
from fem.terms import ALL_TERMS, TERMS
from fem.tracking import Sweep, track
from lvstab.errors import InputError


@dataclass(frozen=True)
class MachSweep:
    """Tracked branches along the trajectory and the onsets; of a controlled vehicle
    the closed loop's, each branch labelled (``labels``: ``rigid``, ``bending k``,
    ``actuator``) at the sweep's start."""

    sweep: Sweep
    onset: Onset
    burnout_mach: float
    labels: list[str] | None = None

    def branches(self, count: int = 6) -> list[int]:
        """Columns of the rigid branches and of the ``count`` lowest elastic modes, one
        column per conjugate pair (the one with ``omega >= 0`` at the start); closed
        loop: the rigid, actuator and first ``count`` bending branches.
        """
        s = self.sweep
        start = s.values[0]
        if self.labels is not None:
            keep = [j for j in range(start.size) if start[j].imag >= 0
                    and (not self.labels[j].startswith("bending")
                         or int(self.labels[j].split()[1]) <= count)
                    and abs(start[j]) > 1e-9]  # the translation's zero: never moves
            return sorted(keep, key=lambda j: abs(start[j]))
        rigid = [j for j in np.flatnonzero(s.rigid) if start[j].imag >= 0]
        elastic = [j for j in np.flatnonzero(~s.rigid) if start[j].imag >= 0
                   and 1 <= s.mode[j] <= count]
        return rigid + sorted(elastic, key=lambda j: s.mode[j])

    def as_dict(self, count: int = 6) -> dict:
        s, o = self.sweep, self.onset.as_dict()
        branches = []
        for j in self.branches(count):
            if self.labels is not None:
                label = self.labels[j]
                kind = label.split()[0]
                number = int(label.split()[1]) if kind in ("bending", "slosh") else 0
            else:
                kind, number = ("rigid" if s.rigid[j] else "elastic"), int(s.mode[j])
            branches.append({"branch": number, "kind": kind,
                             "intervals": [{"start": a, "end": b, "type": t}
                                           for a, b, t in s.intervals(j)]})
        return {
            "onset": {"mach": o["mach"], "type": o["type"] or None,
                      "branch": o["branch"] if o["branch"] >= 0 else None,
                      "frequency": None if o["censored"] else o["frequency"],
                      "censored": o["censored"], "at_start": o["at_start"],
                      **({"gradient": {k: None if np.isnan(v) else v
                                       for k, v in o["gradient"].items()}}
                         if "gradient" in o else {})},
            "rigid_onset": {"mach": o["rigid_mach"], "type": o["rigid_type"] or None},
            "closed_loop": self.labels is not None,
            **({"loop_branch": o.get("loop_branch")} if self.labels is not None else {}),
            "mach_range": [float(s.params[0]), float(s.params[-1])],
            "burnout_mach": self.burnout_mach,
            "omega1": s.omega1,
            "branches": branches,
        }


def mach_sweep(vehicle: Vehicle, params: Parameters | None = None, *, mach_min: float = 0.05,
               mach_max: float = 2.8, n_points: int = 111, method: str = "full",
               profile: PressureProfile = constant_pressure, gradient: bool = False
               ) -> MachSweep:
    """Tracked eigenvalues of one vehicle along its trajectory, and its onsets (with
    ``gradient``, the onset's ``dM*/dtheta`` too)."""
    p = (params or Parameters()).resolved(vehicle.chamber_pressure).take([0])
    traj = trajectories(vehicle, p, profile=profile)
    end = float(min(mach_max, traj.burnout_mach[0]))
    closed = vehicle.spec.control is not None
    solver = Solver(vehicle, method, loop=True) if closed else None

    def evaluate(mach: np.ndarray) -> np.ndarray:
        if closed:  # the closed loop's poles (the onset's own solver)
            mach = np.asarray(mach, dtype=float)
            return solver(p, traj, np.zeros(mach.size, dtype=int), mach)
        batch = flight_system(vehicle, p, np.asarray(mach), traj)
        return eigenvalues(batch.system.matrices()).numpy()

    sweep = track(evaluate, np.linspace(mach_min, end, n_points),
                  n_rigid=0 if closed else vehicle.mesh.n_rigid, watch=24)
    onset = onset_mach(vehicle, p, mach_min=mach_min, mach_max=mach_max, method=method,
                       profile=profile, gradient=gradient and not closed)
    labels = None
    if closed:  # sigma_tol on the structure's omega_1 (as the onset); labels at the start
        sweep = replace(sweep, omega1=vehicle.omega1)
        start = float(sweep.params[0])
        labels = [solver.branch_label(p, traj, 0, start, complex(value))
                  for value in sweep.values[0]]
    return MachSweep(sweep, onset, float(traj.burnout_mach[0]), labels)


@dataclass(frozen=True)
class ThrustSweep:
    """Non-dimensional eigenvalues against ``Q/pi^2`` (``sweep``), and ``critical``: the
    ``Q/pi^2`` of the first elastic instability (``None``: none in range) with its type.
    """

    q_over_pi2: np.ndarray
    sweep: Sweep
    critical: float | None
    critical_type: str | None
    velocity_terms: bool

    def as_dict(self, count: int = 4) -> dict:
        """The critical thrust and the ``count`` lowest bending modes' branches
        (``[re, im]`` pairs, one per ``q_over_pi2``), keyed by mode number.
        """
        s = self.sweep
        start = s.values[0]
        modes = [j for j in np.flatnonzero(~s.rigid) if start[j].imag >= 0
                 and s.mode[j] <= count]
        return {"critical_q_over_pi2": self.critical, "type": self.critical_type,
                "modes": {int(s.mode[j]): [[float(v.real), float(v.imag)] for v in s.values[:, j]]
                          for j in sorted(modes, key=lambda j: s.mode[j])}}


@dataclass(frozen=True)
class ThrustComparison:
    """:func:`thrust_sweep` at one speed with and without the velocity-induced terms."""

    speed: float
    with_terms: ThrustSweep
    without_terms: ThrustSweep

    def as_dict(self) -> dict:
        return {"speed": self.speed, "q_over_pi2": self.with_terms.q_over_pi2.tolist(),
                "with_velocity_terms": self.with_terms.as_dict(),
                "without_velocity_terms": self.without_terms.as_dict()}


def thrust_comparison(vehicle: Vehicle, speed: float, q_range: tuple[float, float] = (0, 12),
                      *, n_points: int = 61, stiffness_scale: float = 1.0
                      ) -> ThrustComparison:
    """The paper's section 5.2 comparison (its Figure 6) at speed ``speed`` (m/s)."""
    if not speed >= 0:
        raise InputError(f"--speed: expected a speed >= 0 in m/s, got {speed!r}")
    with_terms, without = (thrust_sweep(vehicle, speed, q_range, velocity_terms=v,
                                        n_points=n_points, stiffness_scale=stiffness_scale)
                           for v in (True, False))
    return ThrustComparison(speed, with_terms, without)


def thrust_sweep(vehicle: Vehicle, speed: float, q_range: tuple[float, float] = (0.0, 12.0), *,
                 velocity_terms: bool = True, n_points: int = 61,
                 stiffness_scale: float = 1.0, damping: bool = True) -> ThrustSweep:
    """Eigenvalues against ``Q/pi^2`` (``Q = f_t l^2 / EI`` of the stage) at speed ``speed``.

    As the paper's section 5.2: lift-off mass held constant, aerodynamics off,
    ``cdot = f_t / M``, inertia relief ``P(x) = f_t m(x) / M`` with ``m(x)`` the mass
    ahead of ``x``; eigenvalues non-dimensional, ``lambda (rhoA l^4 / EI)^(1/2)`` of the
    stage (nominal ``EI``; ``stiffness_scale`` scales the vehicle's, not the reference).
    "With" the velocity terms means as the vehicle's model form has them (reversed, or
    none when it switches them off). ``damping=False`` drops the structural damping.
    """
    mesh = vehicle.mesh
    EI, rhoA = mesh.element_values("EI")[-1], vehicle.rhoA0[-1]
    length = mesh.length
    scale = float(np.sqrt(rhoA * length**4 / EI))
    share = mass_ahead(mesh, vehicle.rhoA0, mesh.x_quad) / vehicle.mass
    # the model form's velocity-term switch decides what "with" means; its thrust split
    # and mass rate do not apply (no chamber pressure in P(x), constant mass)
    terms = [t for t in vehicle.model.terms(ALL_TERMS) if t not in ("K_AR", "C_AR", "C_rho",
                                                                    "K_nc2")
             and (velocity_terms or t not in VELOCITY_TERMS)]
    negated = vehicle.model.negated

    def evaluate(q: np.ndarray) -> np.ndarray:
        f_t = torch.as_tensor(np.asarray(q) * np.pi**2 * EI / length**2, dtype=DTYPE)
        loads = Loads(speed=speed, acceleration=f_t / vehicle.mass, thrust=f_t,
                      axial_force=f_t[:, None, None] * torch.as_tensor(share)[None])
        props = TABLE.at_rest(vehicle, np.full(f_t.numel(), stiffness_scale))
        system = element_system(mesh, props, loads, terms=terms,
                                zeta=vehicle.zeta if damping else 0.0,
                                omega1=damping_frequency(vehicle.omega1, stiffness_scale),
                                negated=negated)
        return eigenvalues(system.matrices()).numpy() * scale

    grid = np.linspace(*q_range, n_points)
    sweep = track(evaluate, grid, n_rigid=mesh.n_rigid, watch=24)
    crit, _ = critical_parameter(evaluate, *q_range, n_rigid=mesh.n_rigid, n_grid=n_points,
                                 watch=24)
    return ThrustSweep(sweep.params, sweep, None if crit.censored else crit.value,
                       crit.type, velocity_terms)


@dataclass(frozen=True)
class TermTable:
    """Non-dimensional matrix term sizes at one flight state (the paper's Table 3).

    ``rows``: per term ``{"term", "element", "entry", "value", "on"}``; ``held``: the
    note when the Mach number lies past burnout (the state held at burnout), else
    ``None``.
    """

    mach: float
    rows: list[dict]
    held: str | None

    def as_dict(self) -> dict:
        return {"mach": self.mach, "terms": self.rows, "held": self.held}


def held_state(vehicle: Vehicle, mach: float, params: Parameters | None = None
               ) -> tuple[Properties, Loads, str | None]:
    """Element properties and loads of the flight state at ``mach`` (one sample).

    Past burnout the state is held at burnout (mass, thrust, acceleration, axial force,
    altitude) and only the speed and the dynamic pressure at the held altitude follow
    the Mach number; the third value says so (``None`` before burnout).
    """
    from fem.flight.definition.atmosphere import SEA_LEVEL_SPEED_OF_SOUND as c0
    from fem.flight.definition.atmosphere import air

    if not mach >= 0:
        raise InputError(f"--mach: expected a Mach number >= 0, got {mach}")
    p = (params or Parameters()).resolved(vehicle.chamber_pressure).take([0])
    traj = trajectories(vehicle, p)
    burnout = float(traj.burnout_mach[0])
    batch = flight_system(vehicle, p, np.array([min(mach, burnout)]), traj)
    if mach <= burnout:
        return batch.props, batch.loads, None
    speed = mach * c0
    h = float(batch.state.altitude[0, 0])
    q = 0.5 * float(air(h).density) * speed**2
    loads = replace(batch.loads, speed=torch.full_like(batch.loads.speed, speed),
                    dynamic_pressure=torch.full_like(batch.loads.dynamic_pressure, q))
    note = (f"Mach {mach:g} is past burnout (Mach {burnout:.4f}): the state is held at burnout "
            f"(mass, thrust, acceleration, axial force, altitude {h:.0f} m); speed and "
            "dynamic pressure follow the Mach number")
    return batch.props, loads, note


def term_divisors(vehicle: Vehicle) -> dict[str, float]:
    """Eq 61's scales for the first stage-1 element: ``M / (rhoA l)``, ``C / (rhoA c_0)``,
    ``K / (rhoA c_0^2 / l)``, with its lift-off ``rhoA``.
    """
    from fem.flight.definition.atmosphere import SEA_LEVEL_SPEED_OF_SOUND as c0

    rhoA, length = vehicle.rhoA0[stage1_element(vehicle)], vehicle.mesh.length
    return {"M": rhoA * length, "C": rhoA * c0, "K": rhoA * c0**2 / length}


def stage1_element(vehicle: Vehicle) -> int:
    """The first element of the burning stage (the paper's 'first stage')."""
    return int(np.flatnonzero(vehicle.burning)[0])


def term_table(vehicle: Vehicle, mach: float, params: Parameters | None = None) -> TermTable:
    """Non-dimensional first entries of each term (eq 61) for the first stage-1 element.

    ``K`` entries are divided by ``rhoA c_0^2 / l``, ``C`` entries by ``rhoA c_0``, ``M``
    entries by ``rhoA l``; rows name the term, the 1-based local entry and its value,
    with the sign with which the term enters its matrix under the vehicle's model form
    (0 and ``on: false`` for terms it switches off). Past burnout (the paper's Table 3
    is at Mach 3.0, the default vehicle burns out at 2.90) the state is held at burnout
    (:func:`held_state`).
    """
    props, loads, held = held_state(vehicle, mach, params)
    element = stage1_element(vehicle)
    divisors = term_divisors(vehicle)
    on = set(vehicle.model.terms())
    rows = []
    for name in TERMS:
        matrix = TERMS[name].matrix
        E = element_matrices(vehicle.mesh, props, loads, [name],
                             negated=vehicle.model.negated)[matrix][0, element]
        row = _first_entry(name, E.numpy(), divisors[matrix], "first stage-1 element")
        rows.append({**row, "value": row["value"] if name in on else 0.0, "on": name in on})
    rows.append({"term": "K_nc1", "element": "tail element", "entry": [3, 4],
                 "value": float(loads.thrust[0]) / float(divisors["K"]), "on": True})
    return TermTable(float(mach), rows, held)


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
    modulus 1, phase of the largest entry 0) and the eigenvalue.
    """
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


@dataclass(frozen=True)
class ModelFormRow:
    """One model form's results for one vehicle: its switches, elastic onset
    (:class:`fem.flight.search.onset.Onset` of the one sample), rigid-body onset, and the
    rigid pitch
    eigenvalue at lift-off (rest, full thrust; the rigid-body eigenvalue of largest
    modulus, with every term of the form on).
    """

    model: dict
    onset: dict
    rigid_pitch: complex

    def as_dict(self) -> dict:
        o = self.onset
        return {"model": self.model["name"], "switches": {k: v for k, v in self.model.items()
                                                          if k not in ("name", "preset")},
                "onset": {"mach": o["mach"], "type": o["type"] or None,
                          "branch": o["branch"] if o["branch"] >= 0 else None,
                          "frequency": None if o["censored"] else o["frequency"],
                          "censored": o["censored"], "at_start": o["at_start"]},
                "rigid_onset": {"mach": o["rigid_mach"], "type": o["rigid_type"] or None},
                "rigid_pitch_at_rest": [self.rigid_pitch.real, self.rigid_pitch.imag]}


def rigid_pitch_at_rest(vehicle: Vehicle, params: Parameters | None = None,
                        terms=ALL_TERMS) -> complex:
    """The rigid-body eigenvalue of largest modulus at lift-off (Mach 0, full thrust),
    full model, the vehicle's model form applied to ``terms``; ``Im >= 0``.
    """
    from fem.stability import rigid_mask

    p = (params or Parameters()).resolved(vehicle.chamber_pressure).take([0])
    batch = flight_system(vehicle, p, np.array([0.0]), trajectories(vehicle, p), terms=terms)
    values = eigenvalues(batch.system.matrices()).numpy()[0]
    rigid = values[rigid_mask(values, vehicle.mesh.n_rigid)]
    value = rigid[np.argmax(np.abs(rigid))]
    return complex(value.real, abs(value.imag))


def model_form_table(vehicle: Vehicle, params: Parameters | None = None, *,
                     mach_min: float = 0.05, mach_max: float = 2.8, method: str = "reduced",
                     profile: PressureProfile = constant_pressure) -> list[ModelFormRow]:
    """One row per preset (:data:`fem.flight.definition.model_form.PRESET_NAMES`) for the
    vehicle."""
    rows = []
    for name in PRESET_NAMES:
        v = vehicle.with_model(name)
        p = (params or Parameters()).resolved(v.chamber_pressure).take([0])
        onset = onset_mach(v, p, mach_min=mach_min, mach_max=mach_max, method=method,
                           profile=profile).as_dict()
        rows.append(ModelFormRow(v.model.as_dict(), onset, rigid_pitch_at_rest(v, p)))
    return rows
