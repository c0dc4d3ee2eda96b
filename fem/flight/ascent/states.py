"""Flight states of a vehicle along its trajectory, as batched assembler input.

For samples of the uncertain parameters (:mod:`fem.flight.ascent.parameters`) and Mach numbers,
:func:`flight_system` builds the element properties (propellant burned so far,
stiffness scaled), the loads (speed, acceleration, dynamic pressure, thrust, nose
drag, the axial force distribution ``P(x)`` of eq 43 and the slender-body normal
force slope) and the :class:`fem.element_system.ElementSystem` of every state.
Batch order: sample-major, `n_samples x n_mach` flattened.
"""

from dataclasses import dataclass

import numpy as np
import torch

from fem.assembly import Loads, Properties, element_system
from fem.element_system import ElementSystem
from fem.flight.ascent.coefficients import (
    TABLE,
    Table,
    damping_frequency,
    mass_ahead,
    spatial_fields,
)
from fem.flight.ascent.parameters import Parameters
from fem.flight.ascent.trajectory import PressureProfile, State, Trajectories, constant_pressure
from fem.flight.definition.vehicle import Vehicle
from fem.matrices import DTYPE
from fem.terms import ALL_TERMS


def axial_force(vehicle: Vehicle, state: State, x: np.ndarray) -> np.ndarray:
    """Compressive ``P(x)`` (eq 43 generalised): `n_samples x n_mach x *x.shape`.

    ``P(x) = f_s + p_x x + a (∫_0^x rhoA dx + sum m_i [x_i < x]) - p_c A_c [x > l_1]``
    with ``a`` the sensed acceleration, ``rhoA`` the current mass per length (burned
    propellant removed uniformly from the motor) and ``m_i`` the point masses (a jump
    of ``a m_i`` behind each); a tank's liquid rests on its bottom (``a m_L`` there,
    none spread over its segment). At the tail ``P(l^-) = f_t - p_c A_c - a m_tail``.
    """
    burned_per_length = state.burned[..., None] / vehicle.burn_length * vehicle.burning
    rhoA = state.field("rhoA0", element=True) - burned_per_length  # ... x n_elem
    extra = (Ellipsis,) + (None,) * x.ndim
    liquid = 0.0  # the tanks': off their segments, onto their bottoms
    for tank in vehicle.tanks:
        drained = state.field(f"tanks/{tank.name}/flow") * state.time  # gone by its flow
        now = state.field(f"tanks/{tank.name}/liquid") - tank.share * state.burned - drained
        per_length = np.zeros(vehicle.mesh.n_elem)
        per_length[tank.elements] = 1.0 / tank.segment_length
        # the segment has lost what drained; of the rest, the liquid is the tank's
        rhoA = rhoA - np.asarray(now + drained)[..., None] * per_length
        liquid = liquid + np.asarray(now)[extra] * (x > tank.bottom)
    motor = (x > vehicle.motor_front).astype(float)
    port = state.field("port_area")
    port = port[extra] if np.ndim(port) else port
    return (state.nose_drag[extra] + state.friction_per_length[extra] * x
            + state.sensed_acceleration[extra] * (mass_ahead(vehicle.mesh, rhoA, x)
                                                  + vehicle.mesh.point_mass_ahead(x) + liquid)
            - state.chamber_pressure[extra] * port * motor)


@dataclass(frozen=True)
class FlightBatch:
    """Flight states of `n_samples x n_mach` and their element system (batch flattened)."""

    state: State
    system: ElementSystem
    props: Properties
    loads: Loads


def trajectories(vehicle: Vehicle, params: Parameters, *,
                 profile: PressureProfile = constant_pressure,
                 max_mach: float | None = None) -> Trajectories:
    fleet = params.fleet
    p = params.resolved(vehicle.chamber_pressure if fleet is None
                        else fleet.rows("chamber_pressure"))
    return Trajectories(vehicle, nose_drag_scale=p.nose_drag_scale,
                        friction_scale=p.friction_scale, chamber_pressure=p.chamber_pressure,
                        profile=profile, max_mach=max_mach, fleet=fleet)


def flight_system(vehicle: Vehicle, params: Parameters, mach: np.ndarray,
                  trajectory: Trajectories, *, rows: np.ndarray | None = None,
                  terms=ALL_TERMS, table: Table = TABLE) -> FlightBatch:
    """Element system of the samples ``rows`` (default: all) at Mach numbers ``mach``.

    ``mach``: `n_mach` shared, or `n_rows x n_mach` (each sample its own).
    ``trajectory`` must come from :func:`trajectories` with the same ``params``.
    The vehicle's model form (:mod:`fem.flight.definition.model_form`) decides which of
    ``terms`` are on,
    which enter negated, and where the thrust acts as a follower force. The inputs that
    depend on the parameters are the sums of ``table``'s pairs
    (:class:`fem.flight.ascent.coefficients.Table`), the reduced route's parts' own.
    """
    p = params.resolved(trajectory.chamber_pressure)
    if rows is not None:
        p = p.take(np.asarray(rows))
    state = trajectory.at_mach(mach, rows)
    n, m = state.mach.shape
    fleet = state.fleet
    sample = np.repeat(np.arange(n), m)  # the state's sample
    scalars = table.scalars(vehicle, state, p.stiffness_scale, p.normal_force_scale)
    fields = spatial_fields(vehicle, fleet, table)
    t = lambda a: torch.as_tensor(np.asarray(a), dtype=DTYPE)  # noqa: E731
    props = table.properties(fields, scalars, sample)
    sums = {name: t(table.input(name, fields, scalars, sample)) for name in (
        "axial_force", "normal_force_slope", "thrust", "nose_force", "interior_follower")}
    # at a trim angle the velocity terms take c_x = c cos alpha0 (K_A also c_z)
    alpha0 = fleet.full("alpha0")[sample] if "alpha0" in fleet.varied else vehicle.alpha0
    flat = lambda a: np.asarray(a).reshape(-1)  # noqa: E731
    speed = flat(state.speed)
    loads = Loads(speed=t(scalars["c"]), acceleration=t(scalars["cdot"]),
                  cross_speed=t(speed * np.sin(alpha0)), dynamic_pressure=t(scalars["q"]),
                  thrust=sums["thrust"], nose_force=sums["nose_force"],
                  axial_force=sums["axial_force"],
                  normal_force_slope=sums["normal_force_slope"],
                  interior_follower=sums["interior_follower"],
                  interior_node=vehicle.motor_front_node if vehicle.model.consistent_thrust
                  else None)
    stiffness = np.repeat(p.stiffness_scale, m)
    omega1 = damping_frequency(fleet.full("omega1")[sample] if "omega1" in fleet.varied
                               else vehicle.omega1, stiffness)
    zeta = fleet.full("zeta")[sample] if "zeta" in fleet.varied else vehicle.zeta
    model = vehicle.model
    system = element_system(vehicle.mesh, props, loads, terms=model.terms(terms),
                            zeta=t(zeta), omega1=t(omega1), negated=model.negated)
    return FlightBatch(state, system, props, loads)


@dataclass(frozen=True)
class VehicleSummary:
    """A vehicle at a glance: geometry, mass (the point masses' in it, and listed; the
    tanks' liquid and first slosh frequency at lift-off),
    lift-off thrust, the first elastic frequencies at rest, burnout, the model form,
    the parameters used and the assumptions the vehicle file states. SI units;
    frequencies in rad/s.
    """

    name: str
    length: float
    elements: int
    mass: float
    propellant_mass: float
    center_of_mass: float
    thrust: float
    chamber_pressure: float
    throat_area: float
    first_elastic_frequency: float
    elastic_frequencies: list[float]
    burnout_time: float
    burnout_mach: float
    cone_half_angle_deg: float
    damping_ratio: float
    model: dict
    parameters: dict[str, float]
    assumptions: list[str]
    point_masses: list[dict]
    tanks: list[dict]

    def as_dict(self) -> dict:
        from dataclasses import asdict

        return asdict(self)


def tank_summary(vehicle: Vehicle, traj: Trajectories) -> list[dict]:
    """Each tank's liquid, depth and first slosh mode at lift-off (Mach 0)."""
    from fem.flight.definition.tanks import tank_states

    if not vehicle.tanks:
        return []
    ts = tank_states(vehicle, traj.at_mach(np.array([0.0]), np.array([0])))
    out, j = [], 0
    for i, tank in enumerate(vehicle.tanks):
        out.append({"name": tank.name, "liquid": float(ts.liquid[0, i]),
                    "depth": float(ts.liquid[0, i] / ts.column[0, i]),
                    "slosh_mass": float(ts.mass[0, j]),
                    "slosh_frequency": float(np.sqrt(ts.stiffness[0, j] / ts.mass[0, j]))})
        j += tank.modes
    return out


def vehicle_summary(vehicle: Vehicle, params: Parameters | None = None) -> VehicleSummary:
    """Mass, centre of mass, thrust, first frequencies and assumptions of a vehicle."""
    from fem.modes import stationary_modes

    p = (params or Parameters()).resolved(vehicle.chamber_pressure).take([0])
    props = TABLE.at_rest(vehicle, p.stiffness_scale)
    at_rest = element_system(vehicle.mesh, props, terms=("M_T", "M_R", "K_E")).matrices()
    M = at_rest.M
    if vehicle.tanks:  # the liquid frozen where its model puts it
        from fem.flight.definition.tanks import frozen_liquid

        M = M + frozen_liquid(vehicle)
    omega2, _ = stationary_modes(M, at_rest.K)
    omegas = np.sqrt(np.clip(omega2[0, vehicle.mesh.n_rigid :].numpy(), 0, None))[:4]
    traj = trajectories(vehicle, p)
    return VehicleSummary(
        name=vehicle.spec.name, length=vehicle.mesh.length, elements=vehicle.mesh.n_elem,
        mass=vehicle.mass, propellant_mass=vehicle.propellant_mass,
        center_of_mass=vehicle.center_of_mass,
        thrust=vehicle.liftoff_thrust(float(p.chamber_pressure[0])),
        chamber_pressure=float(p.chamber_pressure[0]), throat_area=vehicle.nozzle.A_t,
        first_elastic_frequency=float(omegas[0]),
        elastic_frequencies=[float(w) for w in omegas],
        burnout_time=float(traj.burnout_time[0]), burnout_mach=float(traj.burnout_mach[0]),
        cone_half_angle_deg=vehicle.cone_half_angle_deg, damping_ratio=vehicle.zeta,
        model=vehicle.model.as_dict(),
        parameters={k: float(np.asarray(v)[0]) for k, v in p.as_dict().items()},
        assumptions=list(vehicle.spec.assumptions),
        point_masses=[m.model_dump(exclude={"offset"}) for m in vehicle.spec.masses],
        tanks=tank_summary(vehicle, traj))
