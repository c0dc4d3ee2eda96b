"""The attitude loop (spec section 12; fem.flight.loop.control, fem.flight.loop.margins) against
hand derivations, the closed loop itself and python-control."""

import control as ct
import numpy as np
import pytest
import torch

from fem.feedback import closed_loop
from fem.flight.ascent.parameters import Parameters
from fem.flight.ascent.states import trajectories
from fem.flight.ascent.variants import with_values
from fem.flight.definition.model_form import PRESET_NAMES
from fem.flight.definition.vehicle import load_vehicle
from fem.flight.loop.crossings import gain_margins
from fem.flight.loop.margins import state_margins
from fem.flight.loop.residues import mode_terms, residues
from fem.flight.search.solver import Solver
from fem.flight.studies.margin_studies import slope_nodes

pytestmark = pytest.mark.xdist_group("control")


@pytest.fixture(scope="module")
def controlled():
    return load_vehicle("default-controlled")


def _state(v, mach, method="reduced", solver=None):
    p = Parameters().resolved(v.chamber_pressure)
    traj = trajectories(v, p)
    solver = solver or Solver(v, method)
    m, parts, state = solver.loop_parts(p, traj, np.array([0]), np.atleast_1d(mach))
    return solver, p, traj, m, parts, state


def _stiff(v, **control):
    """The vehicle 1000 times stiffer (every segment's ``E/rho`` by one path) with the
    loop's numbers ``control`` (paths under ``control/``)."""
    values = {f"control/{k}": float(x) for k, x in control.items()}
    stiff = with_values(v, {**{f"segments/{s.name}/E_over_rho": 1000 * s.E_over_rho
                               for s in v.spec.segments}, **values})
    return stiff


@pytest.mark.parametrize("form", PRESET_NAMES)
def test_the_rigid_body_limit_puts_the_pitch_pair_where_designed(controlled, form):
    """Stiffness x1000, actuator 1e4 rad/s, no filter or delay, at the first flight state:
    the closed-loop rigid pitch pair at ``omega_c = 3``, ``zeta_c = 0.9`` within 2 %
    (the spec's check; what is left: the elastic modes, 1000 times stiffer, and the
    actuator, 200 times faster than the pair)."""
    v = _stiff(controlled.with_model(form), **{"actuator/omega": 1e4, "design/omega_c": 3.0})
    assert not v.spec.control.filters and v.spec.control.delay == 0
    solver = Solver(v, "reduced")
    p = Parameters().resolved(v.chamber_pressure)
    values = solver(p, trajectories(v, p), np.array([0]), np.array([0.05]))[0]
    target = 3.0 * (-0.9 + 1j * np.sqrt(1 - 0.81))
    nearest = values[np.argmin(np.abs(values - target))]
    assert abs(nearest - target) < 0.02 * abs(target), (form, nearest)


def test_the_rigid_body_with_its_actuator_is_the_hand_polynomial(controlled):
    """The rigid vehicle (x1000 stiffer, full model) with the actuator (20 rad/s) and
    given gains: with the test's own rigid motions (translation ``t``, rotation ``phi``
    about the centre of mass from ``M``) and ``P(s) = s^2 M + s C + K``, ``a = t^T P t``,
    ``e = t^T P phi``, ``c = phi^T P t``, ``Q = phi^T P phi``, ``beta = t^T b``, ``g =
    -phi^T b``, ``A(s) = w^2 / D(s)`` and ``K(s) = K_p + K_d s``, the characteristic
    polynomial is ``a (Q D + g w^2 K) - c (e D - beta w^2 K)`` (``delta = K theta``). Its
    roots are the product's rigid and actuator poles to 1e-3 (the elastic modes, near
    2000 rad/s, shift them by ``(20 / 2000)^2``)."""
    from fem.flight.definition.control_spec import GainsSpec

    v = _stiff(controlled, **{"actuator/omega": 20.0, "actuator/zeta": 0.6})
    gains = GainsSpec(K_p=0.9, K_d=0.15)
    v = type(v)(v.spec.model_copy(update={"control": v.spec.control.model_copy(
        update={"gains": gains})}))
    _solver, _p, _traj, m, parts, state = _state(v, 0.6, "full")
    mesh = v.mesh
    n_nodes = mesh.n_elem + 1
    full = np.zeros((2, mesh.n_dof_full))
    full[0, : 2 * n_nodes : 2] = 1.0
    full[1, : 2 * n_nodes : 2], full[1, 1 : 2 * n_nodes : 2] = -mesh.x_nodes, -1.0
    t, r = (torch.as_tensor(f[mesh.free]) for f in full)
    M, C, K = m.M[0], m.C[0], m.K[0]
    phi = r - float(t @ M @ r / (t @ M @ t)) * t  # mass-orthogonal to t: about the cg
    b = torch.as_tensor(mesh.reader(v.spec.control.gimbal_station, 0)) * float(state.thrust[0, 0])
    poly = lambda u, w: np.array([float(u @ M @ w), float(u @ C @ w), float(u @ K @ w)])  # noqa: E731
    a, e, c, Q = poly(t, t), poly(t, phi), poly(phi, t), poly(phi, phi)
    beta, g = float(t @ b), -float(phi @ b)
    w2, zw = 20.0**2, 2 * 0.6 * 20.0
    D = np.array([1.0, zw, w2])
    Ks = np.array([0.15, 0.9])
    pa = np.polyadd
    char = pa(np.polymul(a, pa(np.polymul(Q, D), g * w2 * Ks)),
              -np.polymul(c, pa(np.polymul(e, D), -beta * w2 * Ks)))
    want = np.roots(char)
    got = torch.linalg.eigvals(closed_loop(m, parts.feedback()))[0].numpy()
    for root in want:
        nearest = got[np.argmin(np.abs(got - root))]
        assert abs(nearest - root) < 1e-3 * max(abs(root), 1.0), (root, nearest)


def test_the_tail_wags_dog_zeros(controlled):
    """With a nozzle (mass ``m_e`` at ``l_e`` behind the gimbal) the lateral force at
    the gimbal is ``(f_t + m_e l_e s^2) delta``: zeros at ``+-i sqrt(f_t / (m_e l_e))``
    (the force shapes read at the gimbal's own deflection dof)."""
    v = with_values(controlled, {"control/engine/mass": 900.0, "control/engine/arm": 1.2,
                                 "control/engine/inertia": 400.0})
    _, _, _, _, parts, state = _state(v, 0.5, "full")
    tail = v.mesh.reader(v.spec.control.gimbal_station, 0)
    at = int(np.argmax(tail))
    b, h = float(parts.G[0, at, 0]), float(parts.G[0, at, 1])
    zeros = np.roots([h, 0.0, b])
    f_t = float(state.thrust[0, 0])
    np.testing.assert_allclose(np.sort(zeros.imag), [-np.sqrt(f_t / (900 * 1.2)),
                                                     np.sqrt(f_t / (900 * 1.2))], rtol=1e-12)
    assert np.all(np.abs(zeros.real) < 1e-9 * np.abs(zeros.imag))
    slope = v.mesh.reader(v.spec.control.gimbal_station, 1)
    moment = float(parts.G[0, :, 1] @ torch.as_tensor(slope / (slope @ slope)))
    assert moment == pytest.approx(900 * 1.2**2 + 400, rel=1e-9)


def test_a_sensor_at_a_slope_node_removes_the_mode_and_across_it_turns_its_phase(controlled):
    """Both sensors at the second bending mode's slope node (at rest, lift-off) at the
    first flight state: the mode's own term of ``L`` falls by more than 30 dB from a
    station 5 m from the nose; half a metre either side of the node its phase differs
    by 180 deg (to 5 deg: the node at the flight state is not quite the one at rest)."""
    node = slope_nodes(controlled, 2)[1]["stations"][0]

    def term(x):
        v = with_values(controlled, {"control/rate_gyro": x, "control/attitude_sensor": x})
        _, _, _, m, parts, _ = _state(v, 0.05)
        return mode_terms(residues(m, parts), 2)[1][0, 1]

    assert 20 * np.log10(abs(term(5.0)) / abs(term(node))) > 30
    turn = np.degrees(np.angle(term(node + 0.5) / term(node - 0.5)))
    assert abs(abs(turn) - 180) < 5


def _unstable(solver, p, traj, mach, **values):
    v = with_values(solver.vehicle, {f"control/{k}": x for k, x in values.items()})
    s = Solver(v, "reduced")
    vals = s(p, traj, np.array([0]), np.array([mach]))[0]
    return bool(vals.real.max() > 1e-6 * v.omega1)


def test_every_margin_is_confirmed_by_the_closed_loop(controlled):
    """At Mach 2.8: the loop times 0.97 of the upper gain margin is stable, times 1.03
    unstable; the same about the lower one; and a phase rotation: the loop's delay
    block (the second-order Pade all-pass) whose lag first reaches a crossover's phase
    margin, at 0.97 of its delay stable, at 1.03 unstable."""
    solver, p, traj, m, parts, _ = _state(controlled, 2.8)
    sm = state_margins(m, parts)
    high = 10 ** (sm.rigid_gain_margin_high_db[0] / 20)
    low = 10 ** (sm.rigid_gain_margin_low_db[0] / 20)
    assert low < 1 < high
    mach = 2.8
    assert not _unstable(solver, p, traj, mach, gain_scale=0.97 * high)
    assert _unstable(solver, p, traj, mach, gain_scale=1.03 * high)
    assert not _unstable(solver, p, traj, mach, gain_scale=1.03 * low)
    assert _unstable(solver, p, traj, mach, gain_scale=0.97 * low)
    # the loop's own delay block is an exact all-pass, phase -2 atan2(w tau / 2, 1 -
    # (w tau)^2 / 12): it destabilises first where that lag reaches a crossover's margin
    _, omega, L = sm.crossovers
    lag = np.radians((180.0 + np.degrees(np.angle(L)) + 180.0) % 360.0 - 180.0)
    lag = np.where(lag > 0, lag, lag + 2 * np.pi)

    def pade_lag(tau, w):
        return 2 * np.arctan2(w * tau / 2, 1 - (w * tau) ** 2 / 12)

    from scipy.optimize import brentq
    taus = [brentq(lambda t, w=w, g=g: pade_lag(t, w) - g, 1e-9, 1e3 / w) for w, g in
            zip(omega, lag, strict=True) if g < 2 * np.pi * 0.999]
    tau = min(taus)
    assert not _unstable(solver, p, traj, mach, delay=0.97 * tau)
    assert _unstable(solver, p, traj, mach, delay=1.03 * tau)
    # and the rigid crossover's phase margin is one of those lags
    assert np.degrees(lag).min() <= sm.rigid_phase_margin_deg[0] + 1e-9


def _python_control_loop(m, parts):
    """``L`` as a python-control system built here from the numbers alone: the
    structure with the actuator (input ``delta_c``), the sensors and gains, the filter
    sections, the sign of ``1 + L = 0``."""
    M, C, K = (X[0].numpy() for X in (m.M, m.C, m.K))
    b, h = parts.G[0, :, 0].numpy(), parts.G[0, :, 1].numpy()
    w, z = float(parts.omega_a[0]), float(parts.zeta_a[0])
    n = M.shape[0]
    Mi = np.linalg.inv(M)
    A = np.zeros((2 * n + 2, 2 * n + 2))
    A[:n, n : 2 * n] = np.eye(n)
    A[n : 2 * n, :n], A[n : 2 * n, n : 2 * n] = -Mi @ K, -Mi @ C
    # delta'' = w^2 (delta_c - delta) - 2 z w delta' drives h as well as the actuator
    A[n : 2 * n, 2 * n] = Mi @ (b - w * w * h)
    A[n : 2 * n, 2 * n + 1] = -2 * z * w * (Mi @ h)
    A[2 * n, 2 * n + 1] = 1.0
    A[2 * n + 1, 2 * n], A[2 * n + 1, 2 * n + 1] = -w * w, -2 * z * w
    B = np.zeros((2 * n + 2, 1))
    B[n : 2 * n, 0] = w * w * (Mi @ h)
    B[2 * n + 1, 0] = w * w
    Ky = parts.Ky[0].numpy()
    Cout = np.zeros((1, 2 * n + 2))
    Cout[0, :n] = Ky[0] * parts.S_q[0, 0].numpy()
    Cout[0, n : 2 * n] = Ky[1] * parts.S_v[0, 1].numpy()
    plant = ct.ss(A, B, Cout, 0.0)
    chain = ct.ss([], [], [], [[1.0]])
    for b2, b1, b0, a1, a0 in parts.sections:
        chain = ct.tf2ss([float(b2[0]), float(b1[0]), float(b0[0])],
                         [1.0, float(a1[0]), float(a0[0])]) * chain
    return -(chain * plant)


@pytest.mark.parametrize("mach", [0.6, 1.5])  # at 0.6 two rigid-body gain crossovers
def test_the_margins_agree_with_python_control(controlled, mach):
    """A flight state of the controlled vehicle with a low-pass and a notch
    added: the rigid-body gain and phase margins and the first bending mode's phase
    margin against python-control's ``stability_margins`` on the loop built here from
    the numbers (ours bisected on ``L`` to 1e-12, its interpolated on 20001
    frequencies: agreement to 1e-6), and the
    disk margin against its ``disk_margins`` on 20001 frequencies (ours: the maximum
    over some 900 frequencies and every crossover; the two differ by 5e-6, 1e-3
    allowed: a grid maximum)."""
    from fem.flight.definition.control_spec import FilterSpec

    filters = [FilterSpec(type="lowpass", omega=160.0, zeta=0.6),
               FilterSpec(type="notch", omega=270.0, zeta_zero=0.05, zeta_pole=0.5)]
    v = type(controlled)(controlled.spec.model_copy(update={"control": controlled.spec.control
                                                            .model_copy(update={"filters":
                                                                                filters})}))
    _, _, _, m, parts, _ = _state(v, mach)
    sm = state_margins(m, parts)
    L = _python_control_loop(m, parts)
    # python-control's polynomial method overflows at this order: its frequency-data one
    # on a fine grid (relative spacing 5e-4, smooth interpolation: 3e-7 off at 5001)
    omega = np.geomspace(0.05, 600.0, 20_001)
    gm, pm, _, wpc, wgc, _ = ct.stability_margins(ct.frd(L, omega, smooth=True),
                                                  returnall=True)
    split = 0.5 * sm.bending_frequency[0, 0]
    rigid_gm = np.asarray(gm)[np.asarray(wpc) < split]
    low = rigid_gm[rigid_gm < 1].max()
    assert 20 * np.log10(low) == pytest.approx(sm.rigid_gain_margin_low_db[0], rel=1e-6)
    high = rigid_gm[rigid_gm > 1]
    if high.size:
        assert 20 * np.log10(high.min()) == pytest.approx(sm.rigid_gain_margin_high_db[0],
                                                          rel=1e-6)
    else:
        assert np.isnan(sm.rigid_gain_margin_high_db[0])
    pm, wgc = np.asarray(pm), np.asarray(wgc)
    assert np.abs(pm[wgc < split]).min() == pytest.approx(sm.rigid_phase_margin_deg[0], rel=1e-6)
    assert sm.bending_kind[0, 0] == "phase"
    band = (wgc > split) & (wgc < np.sqrt(sm.bending_frequency[0, 0] * sm.bending_frequency[0, 1]))
    assert np.abs(pm[band]).min() == pytest.approx(sm.bending_margin[0, 0], rel=1e-6)
    dm, _, dpm = ct.disk_margins(L, np.geomspace(0.05, 600.0, 20001), skew=0.0)
    assert sm.disk_margin[0] == pytest.approx(float(dm), rel=1e-3)
    # its phase: python-control's own, and the bound 2 atan(alpha / 2) it must equal
    assert sm.disk_phase_margin_deg[0] == pytest.approx(float(dpm), rel=1e-3)
    assert sm.disk_phase_margin_deg[0] == pytest.approx(
        np.degrees(2 * np.arctan(float(dm) / 2)), rel=1e-3)
    # the delay margin: the least lag to -180 deg over python-control's crossovers
    lag = np.radians(np.where(pm > 0, pm, pm + 360.0)) / wgc
    assert sm.delay_margin[0] == pytest.approx(lag.min(), rel=1e-6)


def test_a_crossing_is_found_to_round_off_in_a_dozen_steps():
    """The margins' crossings (:func:`locate_crossing`): a function convex in ``log omega``
    (where plain regula falsi keeps one end: 42 evaluations and still 20 % off for the
    wide brackets), in brackets a grid step wide and a factor e^1.4 wide, found to
    1e-13 in 8 and 14 evaluations here (at most 16 allowed), where bisection takes 40;
    a change at a bracket's end (its value zero there) is that end, and a start whose
    value is not finite is taken as the change, as bisection takes it."""
    from fem.flight.loop.crossings import locate_crossing

    roots = np.array([0.07, 0.3, 2.0, 45.0, 333.0])
    for width in (0.013, 1.0):  # the grid's step in log omega; a wide bracket
        lo = roots * np.exp(-width * np.array([0.3, 0.5, 0.9, 0.1, 0.7]))
        hi = roots * np.exp(0.4 * width)
        calls = []

        def f(w, calls=calls):
            calls.append(1)
            return (w / roots) ** 3 - 1  # convex in log omega

        np.testing.assert_allclose(locate_crossing(f, lo, hi), roots, rtol=1e-13)
        assert len(calls) <= 16, (width, len(calls))
    lo, hi = roots * np.exp(-0.013), roots * np.exp(0.005)  # a grid step
    end = locate_crossing(lambda w: np.log(w / hi), lo, hi)  # zero at hi
    np.testing.assert_allclose(end, hi, rtol=1e-13)
    start = locate_crossing(lambda w: np.where(w == lo, np.nan, w - roots), lo, hi)
    np.testing.assert_allclose(start, lo, rtol=1e-13)


def test_the_gain_margins_are_the_nearest_critical_factors():
    """A stable loop goes unstable at the first critical factor it meets: lowering the
    gain from one, the largest below one (0.5: -6.02 dB), raising it, the smallest
    above (2: +6.02 dB); none on a side: NaN."""
    low, high = gain_margins(np.array([0.3, 3.0, 0.5, 2.0, 40.0]))
    assert low == pytest.approx(20 * np.log10(0.5)) and high == pytest.approx(20 * np.log10(2))
    assert np.isnan(gain_margins(np.array([4.0]))[0])
    assert np.isnan(gain_margins(np.array([0.2]))[1])
    # per state (the margins' batch): each its own nearest factors, NaN where none
    low, high = gain_margins(np.array([0.3, 3.0, 0.5, 2.0, 40.0, 4.0, 0.7]),
                             np.array([0, 0, 0, 0, 0, 2, 3]), 4)
    np.testing.assert_allclose(low, 20 * np.log10([0.5, np.nan, np.nan, 0.7]))
    np.testing.assert_allclose(high, 20 * np.log10([2.0, np.nan, 4.0, np.nan]))


def test_samples_with_their_own_structure_carry_the_loop_in_their_own_basis(controlled):
    """A campaign varying the structure (each sample its own modes and parts) and the
    gyro: each sample's closed-loop poles are those of its own vehicle file alone (the
    per-sample basis carries the loop; both reduced, 16 modes: round-off, 1e-9)."""
    from fem.flight.ascent.variants import Variants

    path = "segments/stage 2/E_over_rho"
    values = {path: np.array([0.9, 1.1]), "control/rate_gyro": np.array([12.0, 16.0])}
    p = Parameters(variants=Variants(values={path: values[path] * 2.564e7,
                                             "control/rate_gyro": values["control/rate_gyro"]}))
    from fem.flight.search.onset import onset_mach

    def alone(i: int):
        return with_values(controlled, {path: float(values[path][i] * 2.564e7),
                                        "control/rate_gyro": float(values["control/rate_gyro"][i])})

    both = onset_mach(controlled, p, mach_max=1.2)
    for i in range(2):
        o = onset_mach(alone(i), Parameters(), mach_max=1.2)
        assert both.censored[i] == o.censored[0]
        assert both.mach[i] == pytest.approx(o.mach[0], rel=1e-9)
    # and the fleet route's closed-loop poles at one state
    from fem.flight.ascent.variants import build_fleet

    fleet, _ = build_fleet(controlled, p.variants, 2)
    solver = Solver(controlled, "reduced", fleet=fleet)
    q = p.with_fleet(fleet).resolved(controlled.chamber_pressure)
    values_fleet = solver(q, trajectories(controlled, q), np.array([0, 1]), np.array([0.8, 0.8]))
    for i in range(2):
        vehicle = alone(i)
        pa = Parameters().resolved(vehicle.chamber_pressure)
        v1 = Solver(vehicle, "reduced")(pa, trajectories(vehicle, pa), np.array([0]),
                                        np.array([0.8]))[0]
        np.testing.assert_allclose(np.sort_complex(values_fleet[i]), np.sort_complex(v1),
                                   rtol=1e-9, atol=1e-9 * np.abs(v1).max())


def test_the_scheduled_gains_do_not_follow_the_process(controlled):
    """A dask worker computes a sample as this process would: the loop's gains at a
    state are the same bits under another hash seed (a three-operand einsum's
    contraction order and a pivoting least-squares solve once made them differ at
    1e-17)."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    code = ("import numpy as np; from tests.fem.test_control import _state; "
            "from fem.flight.definition.vehicle import load_vehicle; "
            "parts = _state(load_vehicle('default-controlled'), 0.8)[4]; "
            "print(repr(parts.Ky.numpy().tobytes().hex()))")
    env = {**os.environ, "PYTHONHASHSEED": "12345", "OMP_NUM_THREADS": "1"}
    other = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           cwd=Path(__file__).parents[2], env=env, timeout=120)
    assert other.returncode == 0, other.stderr
    mine = _state(controlled, 0.8)[4].Ky.numpy().tobytes().hex()
    assert other.stdout.strip().strip("'") == mine


def test_the_filters_gains_at_their_own_frequencies(controlled):
    """A notch's gain at its own frequency is ``zeta_zero / zeta_pole`` and its phase
    zero; a second-order low-pass's is ``1 / (2 zeta)`` at -90 deg; the chain of both at
    each frequency is their product (the sections' response from ``LoopParts.chain``,
    against the formulas written out here)."""
    from fem.flight.definition.control_spec import FilterSpec

    notch = FilterSpec(type="notch", omega=270.0, zeta_zero=0.05, zeta_pole=0.5)
    lowpass = FilterSpec(type="lowpass", omega=160.0, zeta=0.6)
    for filters in ([notch], [lowpass], [lowpass, notch]):
        v = type(controlled)(controlled.spec.model_copy(update={
            "control": controlled.spec.control.model_copy(update={"filters": filters})}))
        _, _, _, _, parts, _ = _state(v, 1.5)
        w = torch.tensor([[270.0, 160.0, 37.0]], dtype=torch.float64)
        got = parts.chain(1j * w)[0].numpy()
        s = 1j * w[0].numpy()
        want = np.ones(3, dtype=complex)
        for f in filters:
            if f.type == "notch":
                want *= ((s**2 + 2 * f.zeta_zero * f.omega * s + f.omega**2)
                         / (s**2 + 2 * f.zeta_pole * f.omega * s + f.omega**2))
            else:
                want *= f.omega**2 / (s**2 + 2 * f.zeta * f.omega * s + f.omega**2)
        np.testing.assert_allclose(got, want, rtol=1e-12)
        if filters == [notch]:
            assert got[0] == pytest.approx(0.05 / 0.5, rel=1e-12)  # real: phase zero
        if filters == [lowpass]:
            assert got[1] == pytest.approx(-1j / (2 * 0.6), rel=1e-12)


def test_a_heavy_nozzle_closed_loop_against_python_control(controlled):
    """A nozzle of 2 t at 1.2 m behind the gimbal (the tail-wags-dog terms: the loop's
    feedthrough of ``delta''`` acts through the nozzle's inertia, a stiffness and a
    damping term of the closed loop): lvstab's closed-loop poles against those of
    python-control's ``feedback`` of the loop the test builds from the numbers
    (``_python_control_loop``: ``b - w^2 h`` and ``-2 zeta w h``), at two flight states.
    Two state matrices of the same system: their eigenvalues agree to round-off times
    the eigenvalues' condition, 1e-7 of the largest modulus allowed."""
    v = with_values(controlled, {"control/engine/mass": 2000.0, "control/engine/arm": 1.2,
                                 "control/engine/inertia": 800.0})
    for mach in (0.6, 1.5):
        _, _, _, m, parts, _ = _state(v, mach, "full")
        assert float(parts.G[0, :, 1].abs().max()) > 0  # the nozzle's inertia is in the loop
        got = torch.linalg.eigvals(closed_loop(m, parts.feedback()))[0].numpy()
        want = ct.feedback(_python_control_loop(m, parts), 1).poles()
        assert got.size == want.size
        scale = np.abs(want).max()
        for root in want:
            assert np.abs(got - root).min() < 1e-7 * scale, (mach, root)


def test_the_loop_of_a_heavy_nozzle_is_python_controls_at_every_frequency(controlled):
    """The frequency response the margins read (``Residues``: the modal partial
    fractions, the nozzle's ``s^2`` terms in them) against python-control's response of
    the state-space loop built from the numbers, with the nozzle's inertia (2 t at
    1.2 m), on the reduced route at 400 points over the margins' grid and off the axis:
    two forms of one rational function, equal to round-off times the eigenvectors'
    condition (1e-8 of each value allowed, 1.3e-10 found; the full route's 114 dof
    make the modal form's eigenvectors ill-conditioned enough for 2e-5 below 0.2
    rad/s). The margins' own path on the axis (``on_axis``) is held to the same, and so
    are a few points at a time (the bisections' complex product)."""
    v = with_values(controlled, {"control/engine/mass": 2000.0, "control/engine/arm": 1.2,
                                 "control/engine/inertia": 800.0})
    w = np.geomspace(0.05, 600.0, 300)
    s = np.concatenate([1j * w, -0.5 + 1j * np.geomspace(0.1, 300.0, 100)])
    for mach in (0.6, 1.5):
        _, _, _, m, parts, _ = _state(v, mach)
        r = residues(m, parts)
        assert float(r.r2.abs().max()) > 0  # the nozzle's terms are in the modal form
        loop = _python_control_loop(m, parts)
        want = np.asarray(loop(s)).reshape(-1)
        np.testing.assert_allclose(r(torch.as_tensor(s)[None])[0].numpy(), want, rtol=1e-8)
        on_axis = r.on_axis(torch.as_tensor(w)[None])[0].numpy()
        np.testing.assert_allclose(on_axis, want[: w.size], rtol=1e-8)
        few = r.on_axis(torch.as_tensor(w[::100])[None])[0].numpy()  # below SMALL points
        np.testing.assert_allclose(few, want[: w.size : 100], rtol=1e-8)


def test_the_slope_nodes_are_where_the_slope_changes_sign(controlled):
    """Each reported node of the first two bending modes' slope is where a direct
    evaluation of the mode's slope on a grid twenty times finer than the study's changes
    sign, to 0.005 m (the fine grid's step is 2.3 mm), and the slope there is nearly zero
    against its largest value (1e-3; a node misplaced by one step of the study's own
    grid, 5 cm, leaves several 1e-3)."""
    from fem.assembly import Properties
    from fem.eigen import ReducedBasis

    mesh = controlled.mesh
    phi = ReducedBasis.of_beam(mesh, Properties.of_mesh(mesh), 4).Phi.numpy()[:, 2:4]
    x = np.linspace(0.0, mesh.length, 16001)
    slope = np.stack([mesh.reader(float(s), 1) for s in x]) @ phi
    for node, k in zip(slope_nodes(controlled, 2), (0, 1), strict=True):
        f = slope[:, k]
        fine = x[np.flatnonzero(np.sign(f[1:]) != np.sign(f[:-1]))]
        assert len(fine) == len(node["stations"]) >= 1
        for station, near in zip(node["stations"], fine, strict=True):
            assert abs(station - near) < 0.005
            at = mesh.reader(float(station), 1) @ phi[:, k]
            assert abs(at) < 1e-3 * np.abs(f).max()
