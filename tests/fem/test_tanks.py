"""Liquid tanks on segment vehicles (fem.flight.definition.tanks): the mass bookkeeping at every
flight state, the axial force on the tank's bottom, the slosh mass on a rigid vehicle
in free flight against the hand-derived characteristic equation, both routes, the
draining tank, and bad input."""

import numpy as np
import pytest
import torch

from fem.eigen import eigenvalues
from fem.flight.ascent.parameters import Parameters
from fem.flight.ascent.states import flight_system, trajectories
from fem.flight.definition.spec import VehicleSpec, default_controlled_spec, default_vehicle_spec
from fem.flight.definition.tanks import augment, tank_states
from fem.flight.definition.vehicle import Vehicle, default_vehicle, load_vehicle
from fem.flight.search.onset import onset_mach
from fem.flight.search.solver import Solver
from lvstab.errors import InputError
from lvstab.schema import validate

TANK = {"name": "RP-1", "segment": "stage 2", "radius": 1.3, "density": 810.0, "fill": 0.3,
        "length": 6.0, "bottom": 22.0, "damping": 0.005}
MACH = np.linspace(0.05, 2.5, 6)


def with_tank(controlled: bool = False, spec=None, **change) -> Vehicle:
    data = (spec or (default_controlled_spec() if controlled else default_vehicle_spec())
            ).model_dump()
    return Vehicle(VehicleSpec.model_validate({**data, "tanks": [{**TANK, **change}]}))


def motor_tank() -> Vehicle:
    """Stage 1's propellant as a liquid (density 1000: the segment's 8354 kg need
    8.354 m^3; a tank of radius 1.3 m and 18 m holds 95.6 m^3), draining with the burn."""
    data = default_vehicle_spec().model_dump()
    tank = {"name": "stage 1 liquid", "segment": "stage 1", "radius": 1.3, "density": 1000.0,
            "drain": "motor", "damping": 0.02, "modes": 2}
    return Vehicle(VehicleSpec.model_validate({**data, "tanks": [tank]}))


def flow_tank(flow: float = 300.0) -> Vehicle:
    """The stage 2 tank draining at its own flow (kg/s) from lift-off (7741 kg; about
    1250 kg gone by burnout at 4.2 s)."""
    return with_tank(drain="flow", flow=flow)


@pytest.mark.parametrize("make", [with_tank, motor_tank, flow_tank],
                         ids=["fill", "motor", "flow"])
def test_structure_fixed_liquid_and_slosh_masses_make_the_vehicle_at_every_state(make):
    v = make()
    p = Parameters().resolved(v.chamber_pressure)
    traj = trajectories(v, p)
    batch = flight_system(v, p, MACH, traj)
    beam = (batch.props.rhoA.numpy() * v.mesh.lengths).sum(1)  # the beam's own, per state
    ts = tank_states(v, batch.state)
    total = beam + ts.fixed_mass.sum(1) + ts.mass.sum(1)
    np.testing.assert_allclose(total, batch.state.mass.reshape(-1), rtol=1e-12)
    np.testing.assert_allclose(ts.fixed_mass.sum(1) + ts.mass.sum(1), ts.liquid.sum(1),
                               rtol=1e-12)
    assert v.mass == default_vehicle().mass  # the liquid is part of its segment's mass
    if v.tanks[0].share:  # draining: the liquid is the segment's propellant left
        burned = batch.state.burned.reshape(-1)
        np.testing.assert_allclose(ts.liquid[:, 0], 8353.8 - burned, rtol=1e-12)
    if v.spec.tanks[0].drain == "flow":  # its own flow: the vehicle loses it as well
        t = batch.state.time.reshape(-1)
        start = v.tank_values["tanks/RP-1/liquid"]
        np.testing.assert_allclose(ts.liquid[:, 0], start - 300.0 * t, rtol=1e-12)
        np.testing.assert_allclose(batch.state.mass.reshape(-1), v.mass
                                   - batch.state.burned.reshape(-1) - 300.0 * t, rtol=1e-12)


def test_the_axial_force_jumps_by_the_liquid_on_the_tanks_bottom():
    """Between the quadrature points either side of the tank's bottom (22 m, also the
    motor's front: the chamber's closure force comes off there), ``P`` grows by the
    liquid's ``a m_L`` besides the beam's own mass and the friction across the gap."""
    v = with_tank()
    p = Parameters().resolved(v.chamber_pressure)
    batch = flight_system(v, p, np.array([0.8]), trajectories(v, p))
    P = batch.loads.axial_force[0].numpy().reshape(-1)  # compressive
    x = v.mesh.x_quad.reshape(-1)
    before = np.argmax(np.where(x < 22.0, x, -np.inf))
    after = np.argmin(np.where(x > 22.0, x, np.inf))
    rhoA = batch.props.rhoA[0].numpy()  # the beam's: stage 2 without its liquid
    e = int(np.argmin(np.abs(v.mesh.x_nodes - 22.0)))  # the first element behind the bottom
    beam = rhoA[e - 1] * (22.0 - x[before]) + rhoA[e] * (x[after] - 22.0)
    s = batch.state
    a, friction = s.sensed_acceleration[0, 0], s.friction_per_length[0, 0]
    closure = s.chamber_pressure[0, 0] * v.port_area
    liquid = v.tank_values["tanks/RP-1/liquid"]
    want = a * (liquid + beam) + friction * (x[after] - x[before]) - closure
    assert P[after] - P[before] == pytest.approx(want, rel=1e-9)
    assert rhoA[e - 1] == pytest.approx(546.0 - liquid / 18.0, rel=1e-12)


def test_slosh_on_a_rigid_vehicle_in_free_flight_has_the_two_body_frequency():
    """A stiff vehicle (EI x 1e4: its first bending mode near 7000 rad/s, 350 times the
    slosh's, so the flexibility moves the slosh frequency by ~(1/350)^2 ~ 1e-5; stiffer
    and the rigid modes' round-off, eps |K|, would show) with inertia and stiffness
    alone: the rigid body (``M_b``, ``J_b`` about its centre of mass ``x_c``) and a
    slosh mass ``m`` on a spring ``k`` at ``x_s`` from the wall beside it. With the
    wall at ``z + d psi`` (``d = x_s - x_c``) the relative motion ``y = u - z - d psi``
    obeys ``y'' = -k (1/m + 1/M_b + d^2/J_b) y``: ``omega^2 = k (1/m + 1/M_b + d^2 /
    J_b)``, the other roots 0."""
    v = with_tank()
    p = Parameters(stiffness_scale=np.array([1e4])).resolved(v.chamber_pressure)
    batch = flight_system(v, p, np.array([0.8]), trajectories(v, p),
                          terms=("M_T", "M_R", "K_E"))
    m0 = batch.system.matrices()
    m, ts, _ = augment(v, batch.state, m0)
    n = m0.M.shape[-1]
    M = m.M[0, :n, :n].numpy()  # the structure with its fixed liquid
    x = v.mesh.x_nodes
    t, r = np.zeros(n), np.zeros(n)
    t[0 : 2 * x.size : 2] = 1.0
    r[0 : 2 * x.size : 2], r[1 : 2 * x.size : 2] = x, 1.0  # w = x, w_x = 1 (p = 3)
    M_b = t @ M @ t
    x_c = (t @ M @ r) / M_b
    J_b = r @ M @ r - M_b * x_c**2
    k, mass, d = ts.stiffness[0, 0], ts.mass[0, 0], ts.station[0, 0] - x_c
    omega = np.sqrt(k * (1 / mass + 1 / M_b + d**2 / J_b))
    values = eigenvalues(m).numpy()[0]
    low = values[np.abs(values) < 100]  # the rigid body's and the slosh's
    assert np.sort(np.abs(low))[-1] == pytest.approx(omega, rel=3e-5)
    # the rigid body's four at zero, to the stiff beam's round-off sqrt(eps |K| / M)
    assert np.sort(np.abs(low))[:4] == pytest.approx(np.zeros(4), abs=5e-3 * omega)
    assert omega > np.sqrt(k / mass)  # the body's recoil stiffens it


def test_both_routes_agree_on_the_tanked_vehicles_onset():
    v = with_tank()
    full = onset_mach(v, Parameters(), method="full").mach[0]
    reduced = onset_mach(v, Parameters(), method="reduced").mach[0]
    assert reduced == pytest.approx(full, abs=1e-4)  # the basis has the liquid frozen in
    assert full != pytest.approx(onset_mach(default_vehicle(), Parameters()).mach[0], abs=0.05)


def test_the_loop_sees_the_slosh_mode_on_both_routes():
    from fem.flight.loop.trajectory_margins import trajectory_margins

    v = with_tank(controlled=True)
    p = Parameters().resolved(v.chamber_pressure)
    out = {}
    for method in ("reduced", "full"):
        solver = Solver(v, method, loop=True)
        tm = trajectory_margins(solver, p, np.array([[0.3, 1.2, 2.0]]))
        assert tm.n_slosh == 1 and "slosh_gain_db" in tm.requirements
        out[method] = tm.margins
    ts = tank_states(v, trajectories(v, p).at_mach(np.array([0.3, 1.2, 2.0])))
    spring = np.sqrt(ts.stiffness / ts.mass)[:, 0]  # the slosh mass on a fixed wall
    f = out["full"].slosh_frequency[:, 0]
    assert np.all(np.abs(f / spring - 1) < 0.1)  # the body's recoil: a few per cent
    np.testing.assert_allclose(out["reduced"].slosh_frequency[:, 0], f, rtol=1e-4)
    np.testing.assert_allclose(out["reduced"].slosh_margin, out["full"].slosh_margin,
                               rtol=1e-3, atol=1e-3)


def test_a_draining_tanks_slosh_follows_its_depth_and_the_acceleration():
    v = motor_tank()
    p = Parameters().resolved(v.chamber_pressure)
    state = trajectories(v, p).at_mach(np.array([0.2, 1.0, 2.0]))
    ts = tank_states(v, state)
    assert np.all(np.diff(ts.liquid[:, 0]) < 0)  # the burn drains it
    a = state.sensed_acceleration.reshape(-1)
    h = ts.liquid[:, 0] / (1000.0 * np.pi * 1.3**2)
    want = np.sqrt(a * 1.84118378 / 1.3 * np.tanh(1.84118378 * h / 1.3))
    np.testing.assert_allclose(np.sqrt(ts.stiffness[:, 0] / ts.mass[:, 0]), want, rtol=1e-8)
    assert ts.mass.shape == (3, 2)  # two modes


@pytest.mark.parametrize(("change", "message"), [
    ({"fill": 0.0}, r"tanks\.0\.fill"),
    ({"fill": 1.2}, r"tanks\.0\.fill"),
    ({"radius": 1.6},
     r"tanks\.RP-1\.radius: expected at most the segment's radius 1\.39599 m, got 1\.6"),
    ({"damping": -0.01}, r"tanks\.0\.damping"),
    ({"segment": "stage 9"}, r"tanks\.RP-1\.segment: no segment named 'stage 9'"),
    ({"bottom": 25.0}, r"tanks\.RP-1: the tank .* must lie in its segment"),
    ({"fill": 0.9}, r"tanks\.RP-1\.fill: the liquid .* must be less than the segment's mass"),
    ({"drain": "motor"}, r"fill: with drain: motor the fill follows"),
    ({"flow": 10.0}, r"flow: expected kg/s \(> 0\) with drain: flow, and only then"),
    ({"drain": "flow"}, r"flow: expected kg/s"),
])
def test_bad_tanks_are_refused_in_one_line(change, message):
    with pytest.raises(InputError, match=message):
        validate(VehicleSpec, {**default_vehicle_spec().model_dump(),
                               "tanks": [{**TANK, **change}]})


def test_without_tanks_the_solver_is_unchanged():
    """No tanks: no new coordinates, the same eigenvalues bit for bit as a vehicle
    whose file has no ``tanks`` key at all."""
    v = default_vehicle()
    same = Vehicle(VehicleSpec.model_validate({**default_vehicle_spec().model_dump(),
                                               "tanks": []}))
    p = Parameters().resolved(v.chamber_pressure)
    a = Solver(v)(p, trajectories(v, p), np.zeros(3, dtype=int), MACH[:3])
    b = Solver(same)(p, trajectories(same, p), np.zeros(3, dtype=int), MACH[:3])
    assert a.shape == (3, 32) and np.array_equal(a, b)
    assert torch.equal(torch.as_tensor(a), torch.as_tensor(b))


def test_a_tanked_test_article_carries_its_liquid_frozen_on_both_routes():
    """The free-free test article at lift-off load: its whitened route and its
    assembled one (a fleet that changes the mass takes it) agree, and both equal the
    vehicle summary's frequencies (the beam with its liquid frozen in)."""
    from fem.flight.ascent.states import vehicle_summary
    from fem.flight.ascent.variants import Fleet
    from fem.flight.studies.modal_survey import Article, fleet_frequencies

    v = with_tank()
    article = Article.of(v)
    whitened = article.frequencies(np.zeros((1, v.mesh.n_elem)), 3)[0]
    assembled = fleet_frequencies(article, Fleet.of(v), np.ones(1), 3, general=True)[0]
    summary = np.array(vehicle_summary(v).elastic_frequencies[:3]) / (2 * np.pi)
    np.testing.assert_allclose(whitened, assembled, rtol=1e-9)
    np.testing.assert_allclose(whitened, summary, rtol=1e-9)
    dry = Article.of(default_vehicle()).frequencies(np.zeros((1, v.mesh.n_elem)), 3)[0]
    assert not np.allclose(whitened, dry, rtol=1e-3)  # the liquid moved, so did they


def test_a_loop_that_destabilises_the_slosh_names_it_as_the_onsets_branch():
    """Twice the loop's gain drives the big tank's slosh (19.8 rad/s) unstable (its
    locus crosses at gain 1.48 at Mach 1): the closed-loop onset's branch is ``slosh 1``
    at the slosh frequency, not a bending mode counted by modulus."""
    from fem.flight.ascent.variants import with_values

    v = with_values(with_tank(controlled=True), {"control/gain_scale": 2.0})
    onset = onset_mach(v, Parameters())
    assert onset.loop_branch[0] == "slosh 1" and not onset.censored[0]
    p = Parameters().resolved(v.chamber_pressure)
    ts = tank_states(v, trajectories(v, p).at_mach(onset.mach))
    spring = np.sqrt(ts.stiffness / ts.mass)[0, 0]
    assert onset.frequency[0] == pytest.approx(spring, rel=0.1)


def test_a_tank_on_its_own_flow_must_last_to_burnout_and_sums_to_the_assembly():
    """The flow's liquid comes off the tank's bottom in the axial force (a part of its
    own on the reduced route, which sums to the projected assembly); a flow that
    empties the tank before burnout is refused with the time it empties."""
    from tests.fem.test_reduced_flight import assert_parts_sum

    v = flow_tank()
    p = Parameters(stiffness_scale=np.array([1.0, 0.97])).resolved(v.chamber_pressure)
    assert_parts_sum(v, p, np.linspace(0.0, 2.5, 5), max_mach=2.6)
    bad = flow_tank(5000.0)  # 7741 kg gone in 1.5 s
    with pytest.raises(InputError, match=r"tanks/RP-1/flow: the tank empties at t = 1\.548 s, "
                                         r"before burnout"):
        trajectories(bad, Parameters().resolved(bad.chamber_pressure))


def test_the_loops_centre_of_mass_and_pitch_inertia_are_the_hand_sums():
    """``default-liquid`` with two point masses (600 kg, 80 kg m^2 at 4 m; 900 kg, 150 kg
    m^2 at the tail) at three flight states, summed by hand from the file's numbers:
    each segment uniform (stage 1 less its burned propellant, stage 2 less its tank's
    liquid), the point masses, and the liquid as its column (depth ``m_L / (rho pi
    R^2)`` on the tank's bottom, its centre half the depth up). The centre of mass
    the loop pitches about (:func:`fem.flight.loop.control.centre_of_mass`) is that sum's;
    the loop's rigid pitch inertia ``J = phi^T M phi`` on the full model is ``int
    rhoA (x - c)^2 + int rhoI`` over the segments, ``m (x - c)^2 + I`` of each point
    mass and ``m (x - c)^2`` of the liquid's fixed and slosh masses at their stations
    (the mesh integrates a rigid rotation exactly): both to 1e-12, the round-off of a
    sum of some sixty terms."""
    from fem.flight.loop.control import centre_of_mass

    base = load_vehicle("default-liquid")
    data = base.spec.model_dump()
    points = [(4.0, 600.0, 80.0), (40.0, 900.0, 150.0)]  # station, mass, inertia
    data["masses"] = [{"name": f"m{k}", "station": x, "mass": mass, "inertia": inertia}
                      for k, (x, mass, inertia) in enumerate(points)]
    v = Vehicle(VehicleSpec.model_validate(data))
    p = Parameters().resolved(v.chamber_pressure)
    mach = np.array([0.3, 1.5, 2.6])
    _, parts, state = Solver(v, "full", loop=True).loop_parts(p, trajectories(v, p),
                                                              np.zeros(3, int), mach)
    x_cg, J = centre_of_mass(v, state), parts.rigid["J"].numpy()
    segments = v.spec.segments
    ends = np.concatenate([[0.0], np.cumsum([s.length for s in segments])])
    a, e = ends[:-1], ends[1:]
    names = [s.name for s in segments]
    tank = v.spec.tanks[0]
    liquid = v.tank_values[f"tanks/{tank.name}/liquid"]
    column = tank.density * np.pi * tank.radius**2
    ts = tank_states(v, state)
    for i, burned in enumerate(np.asarray(state.burned, dtype=float).reshape(-1)):
        rhoA = np.array([s.mass_per_length for s in segments], dtype=float)
        rhoA[names.index("stage 1")] -= burned / 18.0  # the motor burns uniformly
        rhoA[names.index("stage 2")] -= liquid / 18.0  # the tank's liquid leaves the beam
        mass = rhoA * (e - a)
        total = mass.sum() + sum(q[1] for q in points) + liquid
        moment = ((mass * (a + e) / 2).sum() + sum(x * q for x, q, _ in points)
                  + liquid * (tank.bottom - liquid / column / 2))
        c = moment / total
        assert x_cg[i] == pytest.approx(c, rel=1e-12)
        inertia = ((rhoA * ((e - c) ** 3 - (a - c) ** 3) / 3).sum()
                   + (rhoA * np.array([s.I2_over_A for s in segments]) * (e - a)).sum()
                   + sum(q * (x - c) ** 2 + j for x, q, j in points)
                   + ts.fixed_mass[i, 0] * (ts.fixed_station[i, 0] - c) ** 2
                   + (ts.mass[i] * (ts.station[i] - c) ** 2).sum())
        assert J[i] == pytest.approx(inertia, rel=1e-12)
