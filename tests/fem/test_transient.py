"""The vehicle in time (fem.flight.transient): the integrator against closed forms
(order, energy, the adiabatic invariant), a held flight state against the frozen-time
eigenvalues, SciPy's matrix exponential and python-control, and the schedule's nodes
against nodes twice as dense."""

import itertools

import control as ct
import numpy as np
import pytest
import scipy.linalg
import torch
from scipy.integrate import cumulative_trapezoid

from fem.flight.ascent.parameters import Parameters
from fem.flight.ascent.states import trajectories
from fem.flight.definition.vehicle import load_vehicle
from fem.flight.transient.integrator import coarsest_step, integrate
from fem.flight.transient.schedule import schedule
from fem.flight.transient.simulate import Gust, Inputs, simulate
from lvstab.errors import InputError

pytestmark = pytest.mark.xdist_group("control")


def oscillator(omega):
    """``x'' + omega(t)^2 x = 0`` as ``matrix(t)`` of a batch of one."""
    def matrix(t: float) -> torch.Tensor:
        w = float(omega(t))
        return torch.tensor([[[0.0, 1.0], [-w * w, 0.0]]], dtype=torch.float64)
    return matrix


def ramp(w0: float, w1: float, T: float):
    """A frequency from ``w0`` to ``w1`` over ``T`` with zero slope at both ends."""
    return lambda t: w0 + (w1 - w0) * 0.5 * (1 - np.cos(np.pi * min(max(t / T, 0), 1)))


def test_the_integrator_is_fourth_order_when_the_step_is_halved():
    """A slowly stiffening oscillator (50 -> 80 rad/s in 1 s): the error at the end
    against a run with an eighth of the step falls 2^4 = 16 times per halving (12-20:
    the next term's share at these steps)."""
    matrix, T = oscillator(ramp(50.0, 80.0, 1.0)), 1.0
    x0 = torch.tensor([[1.0, 0.0]], dtype=torch.float64)

    def end(dt: float) -> np.ndarray:
        t = torch.linspace(0, T, round(T / dt) + 1, dtype=torch.float64)
        return integrate(x0, t, matrix)[-1, 0].numpy()

    ref = end(1e-3 / 8)
    errors = [np.linalg.norm(end(dt) - ref) for dt in (4e-3, 2e-3, 1e-3)]
    for coarse, fine in itertools.pairwise(errors):
        assert 12 < coarse / fine < 20


def test_the_integrator_creates_no_energy_on_an_undamped_mode():
    """A held undamped mode at 10 steps per period: after 200 periods its energy is
    below the start's, by RK4's own amplification ``|R(i w dt)|^(2 steps)``."""
    w, dt, periods = 30.0, 2 * np.pi / 30.0 / 10, 200
    t = torch.arange(periods * 10 + 1, dtype=torch.float64) * dt
    x = integrate(torch.tensor([[1.0, 0.0]], dtype=torch.float64), t, oscillator(lambda s: w))
    energy = (x[:, 0, 1] ** 2 + w * w * x[:, 0, 0] ** 2).numpy() / 2
    z = w * dt
    R2 = 1 - z**6 / 72 + z**8 / 576  # |R(iz)|^2 of the classical RK4
    assert np.all(np.diff(energy) <= 1e-12 * energy[0])
    assert energy[-1] / energy[0] == pytest.approx(R2 ** (t.numel() - 1), rel=1e-9)


def test_a_slowly_varying_mode_keeps_its_adiabatic_invariant():
    """``x'' + w(t)^2 x = 0`` with ``w`` rising from 40 to 120 rad/s over 3 s (slope
    zero at both ends): the action ``E / w`` is the same at the end, and the amplitude
    falls as ``w^(-1/2)`` (by sqrt(3): not as ``1 / w``, energy kept, nor staying), both
    to the order of the slow variation, ``eps = max w' / w^2`` (0.011)."""
    omega = ramp(40.0, 120.0, 3.0)
    t = torch.linspace(0, 3.0, 12001, dtype=torch.float64)
    x = integrate(torch.tensor([[1.0, 0.0]], dtype=torch.float64), t, oscillator(omega))[:, 0]
    w = np.array([omega(float(s)) for s in t])
    eps = np.max(np.abs(np.gradient(w, t.numpy())) / w**2)
    assert eps < 0.012  # the amplitudes the wrong laws give differ by 0.24 and 0.42
    action = (x[:, 1].numpy() ** 2 + (w * x[:, 0].numpy()) ** 2) / (2 * w)
    assert action[-1] / action[0] == pytest.approx(1.0, abs=eps)
    tail = np.abs(x[-240:, 0].numpy()).max()  # the last 0.06 s: a period at 120
    assert tail == pytest.approx(np.sqrt(40.0 / 120.0), rel=eps)


def _time_at(vehicle, mach: float) -> float:
    traj = trajectories(vehicle, Parameters().resolved(vehicle.chamber_pressure))
    return float(traj.at_mach(np.array([mach])).time[0, 0])


@pytest.mark.parametrize(("name", "mach"), [("default", 1.5), ("default-controlled", 1.0)])
def test_a_held_flight_state_grows_at_the_frozen_time_rate(name, mach):
    """A flight state held fixed (a time-invariant system): the response's component
    along the least stable eigenvector of the state matrix grows (or decays) at its
    eigenvalue's real part, to 1e-3 relative: the open-loop default vehicle past its
    onset (its first bending mode unstable) and the controlled one at Mach 1."""
    vehicle = load_vehicle(name)
    start = _time_at(vehicle, mach)
    inputs = (Inputs(mode_amplitude=1e-3) if name == "default"
              else Inputs(attitude=np.radians(1.0)))
    r = simulate(vehicle, start=start, end=start + 1.0, inputs=inputs, frozen=True,
                 states=True)
    A = r.extras["A"].numpy()
    values, left = scipy.linalg.eig(A, left=True, right=False)
    top = int(np.argmax(values.real))
    amplitude = np.abs(r.extras["states"][0] @ left[:, top].conj())
    rate = np.log(amplitude[-1] / amplitude[0]) / (r.t[-1] - r.t[0])
    assert rate == pytest.approx(values[top].real, rel=1e-3)
    if name == "default":
        assert values[top].real > 0  # past the onset: the flutter in time


def rk4_bound(A: np.ndarray, x0: np.ndarray, tau: np.ndarray, dt: float) -> np.ndarray:
    """The fourth-order rule's error at times ``tau`` from ``x0`` under a constant ``A``,
    twice its leading term: each eigen-component's local error ``|lambda dt|^5 / 120``
    per step, accumulated over the steps and grown with it (`len(tau) x n`)."""
    values, V = np.linalg.eig(A)
    w = np.linalg.solve(V, x0)
    z = np.abs(values * dt)
    steps = tau / dt
    growth = np.exp(np.maximum(values.real, 0)[None] * tau[:, None])
    return 2 * (steps[:, None] * (z**5 / 120)[None] * growth * np.abs(w)[None]) @ np.abs(V).T


def test_the_initial_response_is_the_matrix_exponentials_and_python_controls():
    """The controlled vehicle held at Mach 0.8 from a 1 degree attitude error: the state
    is SciPy's ``expm(A t) x0`` and the attitude python-control's ``initial_response``
    of the same state space, within the integrator's own error (:func:`rk4_bound`)."""
    vehicle = load_vehicle("default-controlled")
    start = _time_at(vehicle, 0.8)
    r = simulate(vehicle, start=start, end=start + 0.5, dt=1e-4, inputs=Inputs(
        attitude=np.radians(1.0)), frozen=True, states=True)
    A, x = r.extras["A"].numpy(), r.extras["states"][0]
    tau = r.t - r.t[0]
    bound = rk4_bound(A, x[0], tau, float(tau[1]))
    assert bound[-1].max() < 1e-3 * np.abs(x[0]).max()  # a test that can see an error
    for i in (len(tau) // 3, len(tau) - 1):
        assert np.all(np.abs(scipy.linalg.expm(A * tau[i]) @ x[0] - x[i]) <= bound[i] + 1e-12)
    row = r.extras["rows"]["attitude"]
    sys = ct.ss(A, np.zeros((A.shape[0], 1)), row[None], 0.0)
    ref = np.asarray(ct.initial_response(sys, T=tau, X0=x[0]).outputs).reshape(-1)
    assert np.all(np.abs(ref - r.outputs["attitude"][0]) <= bound @ np.abs(row) + 1e-12)


def test_the_nodes_are_dense_enough_when_halving_them_changes_nothing_seen():
    """The controlled vehicle from lift-off to burnout after a 1 degree attitude error,
    its matrices at nodes 0.02 s and 0.01 s apart: the attitude, the gimbal angle and
    the bending moment at 20 m agree to 1e-3 of their peaks."""
    vehicle = load_vehicle("default-controlled")
    runs = [simulate(vehicle, inputs=Inputs(attitude=np.radians(1.0)), node_step=h,
                     stations=(20.0,), end=3.0) for h in (0.02, 0.01)]
    for name in ("attitude", "gimbal", "moment@20"):
        a, b = (r.outputs[name][0] for r in runs)
        assert np.abs(a - b).max() < 1e-3 * np.abs(b).max(), name


def test_a_gust_moves_the_vehicle_and_a_bad_window_gust_or_step_is_refused():
    """A 1-cosine gust of 10 m/s over 200 m at 1.5 s turns the controlled vehicle (its
    attitude and gimbal answer only after the gust starts); and the refusals: a window
    past the burn, a gust longer than the flight left, a station off the vehicle, a
    step coarser than the fastest mode allows."""
    vehicle = load_vehicle("default-controlled")
    r = simulate(vehicle, start=1.0, end=2.5, inputs=Inputs(gust=Gust(10.0, 200.0, 1.5)))
    before = r.t < 1.5
    assert np.abs(r.outputs["gimbal"][0, before]).max() == 0.0
    assert np.abs(r.outputs["gimbal"][0]).max() > 1e-4
    with pytest.raises(InputError, match=r"--window: .*outside the burn"):
        simulate(vehicle, start=1.0, end=9.0)
    with pytest.raises(InputError, match=r"--gust: 100000 m is longer than the flight"):
        simulate(vehicle, start=1.0, end=2.0, inputs=Inputs(gust=Gust(5.0, 1e5, 1.2)))
    with pytest.raises(InputError, match=r"--stations: 99 m is off the vehicle"):
        schedule(vehicle, Parameters(), 0.0, 1.0, stations=(99.0,))
    with pytest.raises(InputError, match=r"--dt: 0.05 s is too coarse"):
        simulate(vehicle, start=0.0, end=1.0, dt=0.05)


def test_the_coarsest_step_reads_four_steps_per_period():
    A = torch.tensor([[[0.0, 1.0], [-400.0, 0.0]]], dtype=torch.float64)  # 20 rad/s
    assert coarsest_step(A) == pytest.approx(2 * np.pi / (4 * 20.0), rel=1e-12)


def test_a_steady_wind_pushes_the_vehicle_along_with_it():
    """A steady 5 m/s wind along ``+w`` from rest (no other input): the air's normal force
    on the relative flow sets the vehicle moving along the wind, and a wind twice as
    strong does twice as much (the response is linear in it)."""
    vehicle = load_vehicle("default-controlled")
    wind = (np.array([0.0, 1e5]), np.array([5.0, 5.0]))
    r = simulate(vehicle, start=1.0, end=1.2, inputs=Inputs(wind=wind))
    v = r.outputs["lateral_velocity"][0]
    assert v[0] == 0.0 and np.all(v[1:] > 0)
    twice = simulate(vehicle, start=1.0, end=1.2, inputs=Inputs(wind=(wind[0], 2 * wind[1])))
    np.testing.assert_allclose(twice.outputs["lateral_velocity"][0], 2 * v, rtol=1e-9,
                               atol=1e-15)


def test_a_batch_of_more_samples_than_a_chunk_flies_each_as_alone():
    """34 samples (two chunks of matrices, each with its own trajectories) against the
    last two flown alone: the same attitude and gimbal angle, to 1e-9 of their peaks
    (the trajectories' integration tolerance, 1e-10: a chunk's steps are its own)."""
    from fem.flight.ascent.variants import Variants

    vehicle = load_vehicle("default-controlled")
    gains = np.linspace(0.8, 1.6, 34)

    def params(g):
        return Parameters(variants=Variants(values={"control/gain_scale": g},
                                            scaled=frozenset({"control/gain_scale"})))
    inputs = Inputs(attitude=np.radians(1.0))
    batch = simulate(vehicle, params(gains), start=0.5, end=0.8, inputs=inputs, dt=5e-4)
    for i in (32, 33):
        alone = simulate(vehicle, params(gains[i : i + 1]), start=0.5, end=0.8,
                         inputs=inputs, dt=5e-4)
        for name in ("attitude", "gimbal"):
            np.testing.assert_allclose(batch.outputs[name][i], alone.outputs[name][0],
                                       rtol=0, atol=1e-9 * np.abs(alone.outputs[name]).max())


def flown_through(traj, gust: Gust):
    """The trajectory on a fine Mach grid (sample 0's), and the 1-cosine ``gust``'s wind
    ``wind(t)`` (m/s) along the path integrated here from its speed and time (the
    trapezoidal rule on the 20001 points)."""
    fine = traj.at_mach(np.linspace(0.2, float(traj.burnout_mach[0]) * 0.999, 20001))
    time, speed = fine.time[0], fine.speed[0]
    path = cumulative_trapezoid(speed, time, initial=0)
    entered = np.interp(gust.start, time, path)

    def wind(t: float) -> float:
        x = np.interp(t, time, path) - entered
        inside = 0.0 <= x <= gust.length and t >= gust.start
        return 0.5 * gust.speed * (1 - np.cos(2 * np.pi * x / gust.length)) if inside else 0.0

    return fine, wind


def test_a_gust_on_the_rigid_controlled_vehicle_against_an_adaptive_integration():
    """The rigid controlled vehicle (its two rigid modes: the short-period and drift
    equations the model gives, with the loop) through a 10 m/s, 200 m 1-cosine gust
    entered at 1.5 s: the peak angle of attack is SciPy's DOP853 integration of the same
    equations with the gust written out here, along the path integrated here from the
    trajectory's own speed and time: the peak to 1e-4, every instant to 5e-4 of it (the
    schedule's path is linear between nodes 0.02 s apart: 0.01 m off at 200 m/s^2, which
    the wind's slope, 2 pi / 200 m times its 5 m/s, makes 3e-4 of the gust's angle)."""
    from scipy.integrate import solve_ivp

    vehicle = load_vehicle("default-controlled")
    gust = Gust(10.0, 200.0, 1.5)
    r = simulate(vehicle, start=1.0, end=2.5, k=2, inputs=Inputs(gust=gust), dt=2e-3)
    s = schedule(vehicle, Parameters(), 1.0, 2.5, k=2)
    traj = trajectories(vehicle, Parameters().resolved(vehicle.chamber_pressure))
    fine, wind = flown_through(traj, gust)
    time, speed = fine.time[0], fine.speed[0]

    def rhs(t, x):
        A = s.matrix(t)[0].numpy()
        b = s.interpolate(s.columns["gust"], t)[0].numpy()
        return A @ x + b * wind(t)

    ref = solve_ivp(rhs, (1.0, 2.5), np.zeros(s.size), method="DOP853", t_eval=r.t,
                    rtol=1e-11, atol=1e-13, max_step=2e-3)
    rows = {k: np.array([s.interpolate(s.rows[k], t)[0].numpy() for t in r.t])
            for k in ("attitude", "lateral_velocity")}
    theta = (rows["attitude"] * ref.y.T).sum(1)
    drift = (rows["lateral_velocity"] * ref.y.T).sum(1)
    w = np.array([wind(t) for t in r.t])
    alpha = theta - (drift - w) / np.interp(r.t, time, speed)
    ours = r.outputs["angle_of_attack"][0]
    assert np.abs(ours).max() == pytest.approx(np.abs(alpha).max(), rel=1e-4)
    assert np.abs(ours - alpha).max() < 5e-4 * np.abs(alpha).max()
    assert np.abs(alpha).max() > 0.5 * gust.speed / speed.max()  # the gust's own angle's order


def test_the_full_route_in_time_is_what_the_reduced_one_converges_to():
    """The controlled vehicle on the full model (every mesh dof; the exponential midpoint
    rule, 1 ms steps) after a 1 degree attitude error and a short gust: the reduced
    route's attitude, gimbal angle, angle of attack and bending moment at 20 m approach
    it as modes are added, 16 modes at least five times closer than 6, and within 1e-4
    of the peaks for the rigid loop's outputs (the moment, an internal load, keeps the
    truncated modes' share: 2e-3)."""
    vehicle = load_vehicle("default-controlled")
    inputs = Inputs(attitude=np.radians(1.0), gust=Gust(10.0, 60.0, 1.05))
    full = simulate(vehicle, start=1.0, end=1.4, method="full", inputs=inputs,
                    stations=(20.0,), dt=1e-3)
    errors = {}
    for k in (6, 16):
        r = simulate(vehicle, start=1.0, end=1.4, k=k, inputs=inputs, stations=(20.0,))
        errors[k] = {n: np.abs(np.interp(full.t, r.t, r.outputs[n][0]) - full.outputs[n][0]
                               ).max() / np.abs(full.outputs[n][0]).max()
                     for n in ("attitude", "gimbal", "angle_of_attack", "moment@20")}
    for name, e16 in errors[16].items():
        assert e16 < errors[6][name] / 5, name
        assert e16 < (2e-3 if name == "moment@20" else 1e-4), name


def test_a_gust_on_the_rigid_controlled_vehicle_against_the_short_period_equations():
    """A 10 m/s, 200 m 1-cosine gust on the rigid vehicle (its two rigid modes) with a
    PD loop of constant gains, the matrices held at 1.5 s (``frozen``: the path flown
    through the gust and the speed of the angle of attack still the trajectory's): the
    peak angle of attack is that of the short-period and drift equations written out
    here and integrated by SciPy's DOP853. The hand model in ``w = a + b x`` (x from
    the nose, ``theta = -b``): the assembled rigid mass (its mass and centre:
    tests/fem/test_vehicle_masses.py); slender-body aerodynamics
    ``f = q dCN (theta - (w' - w_g) / V)``, its three moments ``int dCN x^k`` by the
    mesh's quadrature; the follower thrust and nose drag turning with the body,
    ``-(T - D) b`` on the translation, and the axial inertia and friction on the
    rotation (virtual work of the axial forces through the second-order shortening
    ``-x b^2 / 2``), ``-(m cdot x_cg + p_x L^2 / 2) b``; the gimbal's force ``T delta``
    at its station; the second-order actuator on ``K_p theta + K_d theta'``. Its six
    eigenvalues are the schedule's to 1e-6 of the largest (the reduced route's two
    modes span the same motions); the peak angle of attack to 1e-4 and every instant
    to 5e-4 of it (the schedule's path, linear between nodes, as in the test above). A
    wrong sign, size or station of the gust's force moves the peak by its own order."""
    from scipy.integrate import solve_ivp

    from fem.flight.ascent.states import flight_system
    from fem.flight.definition.control_spec import GainsSpec

    base = load_vehicle("default-controlled")
    K_p, K_d = 0.9, 0.15
    vehicle = type(base)(base.spec.model_copy(update={"control": base.spec.control.model_copy(
        update={"gains": GainsSpec(K_p=K_p, K_d=K_d)})}))
    t0, t1, gust = 1.5, 2.5, Gust(10.0, 200.0, 1.6)
    r = simulate(vehicle, start=t0, end=t1, k=2, frozen=True, inputs=Inputs(gust=gust),
                 dt=2e-3, states=True)
    p = Parameters().resolved(vehicle.chamber_pressure)
    traj = trajectories(vehicle, p)
    fine, wind = flown_through(traj, gust)
    time, speed = fine.time[0], fine.speed[0]
    mach0 = np.array([np.interp(t0, time, fine.mach[0])])
    st = traj.at_mach(mach0)
    m, T, D, p_x, q, V, cdot = (float(getattr(st, f)[0, 0]) for f in (
        "mass", "thrust", "nose_drag", "friction_per_length", "dynamic_pressure", "speed",
        "acceleration"))
    mesh = vehicle.mesh
    nodes = 2 * (mesh.n_elem + 1)
    rigid = np.zeros((mesh.n_dof_full, 2))
    rigid[:nodes:2, 0] = 1.0  # the translation
    rigid[:nodes:2, 1], rigid[1:nodes:2, 1] = mesh.x_nodes, 1.0  # w = x
    E = torch.as_tensor(rigid[mesh.free])
    M_fe = flight_system(vehicle, p, mach0, traj, terms=("M_T", "M_R")).system.matrices().M[0]
    M = (E.T @ M_fe @ E).numpy()
    assert M[0, 0] == pytest.approx(m, rel=1e-12)
    x_cg, L = M[0, 1] / M[0, 0], mesh.length
    weights = mesh.lengths[:, None] * mesh.rule[1][None, :]
    S0, S1, S2 = (float(np.sum(weights * vehicle.aero_slope() * mesh.x_quad**k))
                  for k in (0, 1, 2))
    c = vehicle.spec.control
    x_g, w_a, z_a = c.gimbal_station, c.actuator.omega, c.actuator.zeta
    K = np.array([[0.0, T - D + q * S0], [0.0, m * cdot * x_cg + p_x * L**2 / 2 + q * S1]])
    C = q / V * np.array([[S0, S1], [S1, S2]])
    Minv = np.linalg.inv(M)
    A = np.zeros((6, 6))  # (a, b, a', b', delta, delta')
    A[0:2, 2:4] = np.eye(2)
    A[2:4, 0:2], A[2:4, 2:4] = -Minv @ K, -Minv @ C
    A[2:4, 4] = Minv @ np.array([T, T * x_g])
    A[4, 5] = 1.0
    A[5, 1], A[5, 3], A[5, 4], A[5, 5] = -w_a**2 * K_p, -w_a**2 * K_d, -w_a**2, -2 * z_a * w_a
    gust_force = Minv @ (q / V * np.array([S0, S1]))
    ours = np.sort_complex(np.linalg.eigvals(r.extras["A"].numpy()))
    hand = np.sort_complex(np.linalg.eigvals(A))
    assert np.abs(ours - hand).max() < 1e-6 * np.abs(hand).max()

    def rhs(t, y):
        out = A @ y
        out[2:4] += gust_force * wind(t)
        return out

    y = solve_ivp(rhs, (t0, t1), np.zeros(6), method="DOP853", t_eval=r.t, rtol=1e-11,
                  atol=1e-13, max_step=2e-3).y
    w = np.array([wind(t) for t in r.t])
    alpha = -y[1] - (y[2] + y[3] * x_cg - w) / np.interp(r.t, time, speed)
    ours = r.outputs["angle_of_attack"][0]
    assert np.abs(ours).max() == pytest.approx(np.abs(alpha).max(), rel=1e-4)
    assert np.abs(ours - alpha).max() < 5e-4 * np.abs(alpha).max()
    assert np.abs(alpha).max() > 0.5 * gust.speed / speed.max()  # the gust's own angle's order
