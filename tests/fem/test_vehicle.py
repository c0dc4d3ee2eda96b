import numpy as np
import pytest
import yaml
from scipy.integrate import solve_ivp

from fem.flight.ascent.parameters import Parameters
from fem.flight.ascent.states import axial_force, flight_system, trajectories
from fem.flight.definition.aerodynamics import nose_axial_coefficient, skin_friction_coefficient
from fem.flight.definition.atmosphere import SEA_LEVEL_SPEED_OF_SOUND, air
from fem.flight.definition.vehicle import default_vehicle, load_vehicle
from lvstab.errors import InputError


def test_default_vehicle_follows_the_spec_assumptions():
    v = default_vehicle()
    spec = v.spec
    # the spec's figures are stated to 3-4 digits; each tolerance is half their last digit
    assert v.mesh.n_elem == 56 and v.mesh.length == pytest.approx(40.0)
    for s in spec.segments:  # equal-wall rule for the nose, 546 kg/m for the stages
        assert s.mass_per_length == pytest.approx(546 * np.sqrt(s.I2_over_A / 0.9744), rel=1e-9)
    assert v.mass == pytest.approx(21.5e3, rel=1e-3)  # lift-off mass about 21.5 t
    stage = v.mesh.element_values("EI")[-1]
    assert stage == pytest.approx(1.364e10, rel=1e-3)  # EI about 1.364e10 N m^2
    assert v.propellant_mass == pytest.approx(0.85 * 546 * 18)
    assert v.cone_half_angle_deg == pytest.approx(34, abs=0.5)  # "about 34 degrees"
    assert v.omega1 == pytest.approx(72, rel=0.02)  # about 72 rad/s
    assert v.zeta == pytest.approx(0.05 / (4 * np.pi))
    assert v.motor_front == pytest.approx(22.0)


def write(tmp_path, data: dict):
    path = tmp_path / "vehicle.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize(("edit", "message"), [
    (lambda d: d["motor"].update(burning_segments=["stage 3"]), "no segment named 'stage 3'"),
    (lambda d: d["segments"][0].update(length=-1), "segments.0.length: Input should be greater"),
    (lambda d: d["motor"].update(throat_area=0.4), "exactly one of target_thrust, throat_area"),
    (lambda d: d["segments"][6].update(propellant_fraction=1.5), "propellant_fraction"),
    (lambda d: d.update(colour="red"), "unknown key 'colour'"),
    (lambda d: d["flight"].update(mach_reference="sonic"), "'sea_level' or 'local'"),
])
def test_bad_vehicle_files(tmp_path, edit, message):
    from importlib import resources
    text = resources.files("fem.flight.definition").joinpath(
        "data/default_vehicle.yaml").read_text()
    data = yaml.safe_load(text)
    edit(data)
    with pytest.raises(InputError, match=message):
        load_vehicle(write(tmp_path, data))


def time_domain(v, p_c: float, drag: float, friction: float):
    """Independent reference: eq 59 integrated in time, burnout as a terminal event."""
    nozzle = v.nozzle

    def rhs(t, y):
        c, h, m_b = y
        atm = air(h)
        mach = c / SEA_LEVEL_SPEED_OF_SOUND
        perf = nozzle.performance(p_c, float(atm.pressure))
        q = 0.5 * float(atm.density) * c * c
        f_s = drag * float(nose_axial_coefficient(mach, v.cone_half_angle_deg)) * q \
            * v.reference_area
        re = float(atm.density) * c * 40.0 / float(atm.viscosity)
        friction_force = friction * float(skin_friction_coefficient(re)) * q * v.wetted_area
        return [(float(perf.thrust) - f_s - friction_force) / (v.mass - m_b), c,
                float(perf.mass_flow)]

    def burnout(t, y):
        return v.propellant_mass - y[2]
    burnout.terminal = True
    return solve_ivp(rhs, (0, 20), [0, 0, 0], events=burnout, rtol=1e-11, atol=1e-9,
                     dense_output=True)


def test_batched_trajectories_equal_the_time_domain_reference(rng):
    v = default_vehicle()
    n = 4
    p = Parameters(nose_drag_scale=rng.uniform(0.8, 1.2, n),
                   friction_scale=rng.uniform(0.8, 1.2, n),
                   chamber_pressure=rng.uniform(6.5e6, 7.5e6, n))
    traj = trajectories(v, p)
    states = traj.at_mach(np.array([0.5, 1.0, 2.0]))
    for i in range(n):
        ref = time_domain(v, p.chamber_pressure[i], p.nose_drag_scale[i], p.friction_scale[i])
        t_burn = ref.t_events[0][0]
        # both integrators run at rtol 1e-10..1e-11; event location and dense output keep
        # about 1e-8; 1e-7 (1e-6 for the altitude, an integral of the speed) is their sum
        assert traj.burnout_time[i] == pytest.approx(t_burn, rel=1e-7)
        c_burn = ref.y_events[0][0][0]
        assert traj.burnout_mach[i] == pytest.approx(c_burn / SEA_LEVEL_SPEED_OF_SOUND, rel=1e-7)
        for j in range(3):
            y = ref.sol(states.time[i, j])
            assert states.speed[i, j] == pytest.approx(y[0], rel=1e-7)
            assert states.altitude[i, j] == pytest.approx(y[1], rel=1e-6)
            assert states.burned[i, j] == pytest.approx(y[2], rel=1e-7)


def test_mass_bookkeeping_along_the_trajectory():
    v = default_vehicle()
    traj = trajectories(v, Parameters())
    mach = np.linspace(0.05, 2.8, 12)
    batch = flight_system(v, Parameters(), mach, traj)
    state = batch.state
    # element masses add up to M0 - burned, and the burn rate is the nozzle's flow
    element_mass = (batch.props.rhoA.numpy() * v.mesh.lengths).sum(axis=1)
    # sums of 56 element masses: round-off only
    np.testing.assert_allclose(element_mass, (v.mass - state.burned).reshape(-1), rtol=1e-12)
    rate = (batch.props.rhoA_dot.numpy() * v.mesh.lengths).sum(axis=1)
    np.testing.assert_allclose(-rate, state.mass_flow.reshape(-1), rtol=1e-12)
    assert np.all(np.diff(state.burned[0]) > 0)
    # only the motor burns; rhoI follows rhoA
    untouched = ~v.burning
    np.testing.assert_allclose(batch.props.rhoA.numpy()[:, untouched], v.rhoA0[untouched][None]
                               * np.ones((mach.size, 1)))
    np.testing.assert_allclose(batch.props.rhoI.numpy(), batch.props.rhoA.numpy() * v.I2_over_A)
    # burnout near Mach 2.9 (spec section 7)
    assert traj.burnout_mach[0] == pytest.approx(2.9, abs=0.05)  # spec: "near Mach 2.9"


def test_axial_force_ends():
    """P(0) = f_s and P(l^-) = f_t - p_c A_c (spec section 5), jump p_c A_c at l_1."""
    v = default_vehicle()
    traj = trajectories(v, Parameters())
    state = traj.at_mach(np.array([0.3, 1.0, 2.5]))
    x = np.array([0.0, v.motor_front - 1e-9, v.motor_front + 1e-9, v.mesh.length])
    P = axial_force(v, state, x)[0]
    # P is a sum of four terms of the same size: round-off; the jump at l_1 is taken
    # 2e-9 m apart, where the inertia relief changes P by 1e-6 of p_c A_c
    np.testing.assert_allclose(P[:, 0], state.nose_drag[0], rtol=1e-12)
    np.testing.assert_allclose(P[:, 3], state.thrust[0] - state.chamber_pressure[0] * v.port_area,
                               rtol=1e-9)
    np.testing.assert_allclose(P[:, 1] - P[:, 2], state.chamber_pressure[0] * v.port_area,
                               rtol=1e-6)


def test_gravity_option_lowers_the_acceleration_by_g():
    v = default_vehicle()
    spec = v.spec.model_copy(update={"flight": v.spec.flight.model_copy(update={"gravity": True})})
    from fem.flight.definition.vehicle import Vehicle
    heavy = Vehicle(spec)
    s0 = trajectories(v, Parameters()).at_mach(np.array([1.0]))
    s1 = trajectories(heavy, Parameters()).at_mach(np.array([1.0]))
    # the same speed is reached later, the sensed acceleration still carries the thrust
    assert s1.time[0, 0] > s0.time[0, 0]
    f = trajectories(heavy, Parameters()).forces(s1.speed[0], s1.altitude[0], s1.burned[0])
    assert f["cdot"][0] == pytest.approx(f["sensed"][0] - 9.80665)
