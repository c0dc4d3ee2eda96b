"""Slosh pendulums in a data book (CR-826 Sec. 3.3.1.2, Eqs. 74-82): the plant against
the book's own elimination (Eqs. 79-81: the open loop's slosh pole and zero), the
closed loop against the characteristic polynomial of Eq. (79) with Fig. 10's loop
multiplied out by hand, the slosh mode's margin against python-control, and the input
checks. The numbers: Appendix A.1-A.2 at 72 s (docs/examples/cr826-slosh.yaml)."""

import control as ct
import numpy as np
import pytest
import torch
import yaml

from fem.feedback import closed_loop
from fem.flight.databook.cr826 import EXAMPLES
from fem.flight.databook.plant import DataBook
from fem.flight.databook.spec import databook_spec
from fem.flight.loop.margins import state_margins
from fem.flight.loop.residues import residues
from lvstab.errors import InputError

# A.1-A.2 at 72 s, US units (the formulas are unit-consistent: 1/s^2)
INERTIA, T_C, L_C, M0, U0DOT = 2.42e6, 342000.0, 32.3, 5058.0, 66.3
M_P, L_P, L_HINGE = 388.0, 2.73, 5.56
K_A, K_R, K_C = 2.0, 0.4, 15.0


def one_pendulum(aero: bool = False) -> DataBook:
    """The 72 s example with its first pendulum only; without aerodynamics (Eq. 77's
    assumption) unless ``aero``."""
    data = yaml.safe_load((EXAMPLES / "cr826-slosh.yaml").read_text())
    point = data["flight_points"][0]
    point["slosh"] = point["slosh"][:1]
    if not aero:
        point["normal_force_slope"] = 0.0
    return DataBook(databook_spec(data))


def eq80_81() -> tuple[float, float]:
    """omega_p^2 and omega_r^2 of Eqs. (80)-(82) from the tabulated numbers."""
    mu_p, r2 = M_P * L_HINGE * U0DOT / INERTIA, INERTIA / M0
    wp2 = ((1 + M_P / M0) * U0DOT + (L_HINGE - L_P) * mu_p) / L_P
    wr2 = wp2 - mu_p / L_P * (L_HINGE - L_P - r2 / L_C)
    assert mu_p == pytest.approx(0.0591, abs=5e-5)  # A.2's mu_P1 at 72 s, as printed
    return wp2, wr2


def plant(book: DataBook, s: np.ndarray) -> np.ndarray:
    """The attitude sensor's reading per unit delta at ``s``: the margins' residue form
    with the law reduced to a unit attitude gain, no sections and an actuator of
    bandwidth 1e12 (1 to 1e-11 at these frequencies)."""
    from dataclasses import replace

    m, parts = book.loop_parts(book.points)
    r = residues(m, parts)
    unit = replace(parts, Ky=torch.tensor([[1.0, 0.0]], dtype=torch.float64), sections=[],
                   actuator_order=1, omega_a=torch.tensor([1e12], dtype=torch.float64))
    r = type(r)(r.poles, r.r0, r.r2, unit, r.kinds)
    return -r(torch.as_tensor(s, dtype=torch.complex128)[None]).numpy()[0]


def test_the_slosh_pole_and_zero_are_eqs_80_and_81():
    """Eq. (79): theta / delta = mu_c (s^2 + omega_r^2) / (s^2 (s^2 + omega_p^2)) without
    aerodynamics: lvstab's open-loop structure has the pole +-i omega_p (1e-10) and its
    sensor reading the zero +-i omega_r (the reading there 1e-8 of its size a tenth
    away)."""
    wp2, wr2 = eq80_81()
    book = one_pendulum()
    m, parts = book.loop_parts(book.points)
    poles = residues(m, parts).poles.numpy()[0]
    assert np.abs(poles - 1j * np.sqrt(wp2)).min() < 1e-10 * np.sqrt(wp2)
    at = plant(book, np.array([1j * np.sqrt(wr2), 1.1j * np.sqrt(wr2)]))
    assert abs(at[0]) < 1e-8 * abs(at[1])


def test_the_closed_loop_is_eq_79s_with_fig_10s_loop():
    """1 + K_A K_c mu_c (K_R s + 1)(s^2 + omega_r^2) / ((s + K_c) s^2 (s^2 + omega_p^2))
    = 0, multiplied out by hand: lvstab's closed-loop poles (the drift's two at the
    origin aside) are its roots, to 1e-8."""
    wp2, wr2 = eq80_81()
    mu_c = T_C * L_C / INERTIA
    book = one_pendulum()
    book = type(book)(book.spec.model_copy(update={"control": book.spec.control.model_copy(
        update={"gains": type(book.spec.control.gains)(K_p=1.0, K_d=K_R)})}))
    m, parts = book.loop_parts(book.points)
    values = torch.linalg.eigvals(closed_loop(m, parts.feedback()))[0].numpy()
    ours = values[np.abs(values) > 1e-9]
    hand = (np.polymul(np.polymul([1.0, K_C], [1.0, 0.0, 0.0]), [1.0, 0.0, wp2])
            + np.concatenate([[0.0, 0.0], K_A * K_C * mu_c * np.polymul([K_R, 1.0],
                                                                         [1.0, 0.0, wr2])]))
    for root in np.roots(hand):
        assert np.abs(ours - root).min() < 1e-8 * max(1.0, abs(root))


def test_the_slosh_modes_margin_against_python_control():
    """With aerodynamics and both pendulums (the example file): the slosh modes are
    named from their eigenvectors, each phase stabilised; the first one's phase margin
    is python-control's at the gain crossovers in its band, the loop built here from
    lvstab's own residues by the frequency-data route (independent crossover search,
    1e-5 degree)."""
    book = DataBook(databook_spec(yaml.safe_load((EXAMPLES / "cr826-slosh.yaml").read_text())))
    m, parts = book.loop_parts(book.points)
    sm = state_margins(m, parts)
    assert sm.slosh_margin.shape == (1, 2) and list(sm.slosh_kind[0]) == ["phase", "phase"]
    r = residues(m, parts)
    omega = np.geomspace(0.5, 60.0, 60_001)
    L = r(torch.as_tensor(1j * omega)[None]).numpy()[0]
    _, pm, _, wpc, wgc, _ = ct.stability_margins(ct.frd(L, omega, smooth=True),
                                                 returnall=True)
    pm, wpc, wgc = (np.asarray(a) for a in (pm, wpc, wgc))
    f = sm.slosh_frequency[0]
    lo, hi = f[0] * np.exp(-0.2), np.sqrt(f[0] * f[1])
    near = np.abs(pm[(wgc >= lo) & (wgc <= hi)])
    assert near.size and near.min() == pytest.approx(sm.slosh_margin[0, 0], abs=1e-5)
    # the crossings inside the slosh bands are the slosh modes', not the rigid body's:
    # the loop's phase crossovers there (4.9 and 5.2 rad/s) give the rigid body no upper
    # gain margin, and its phase margin is python-control's at the crossover below them
    assert ((wpc > lo) & (wpc < f[1] * np.exp(0.2))).sum() == 2
    assert np.isnan(sm.rigid_gain_margin_high_db[0])
    assert np.abs(pm[wgc < lo]).min() == pytest.approx(sm.rigid_phase_margin_deg[0], abs=1e-5)


def test_slosh_needs_the_physical_quantities():
    data = yaml.safe_load((EXAMPLES / "cr826-slosh.yaml").read_text())
    data["flight_points"][0].pop("axial_acceleration")
    with pytest.raises(InputError, match="missing: axial_acceleration"):
        databook_spec(data)
    data = yaml.safe_load((EXAMPLES / "cr826-slosh.yaml").read_text())
    data["flight_points"][0]["slosh"][0]["length"] = -1
    with pytest.raises(InputError, match=r"flight_points\.0\.slosh\.0\.length"):
        databook_spec(data)


def test_the_slosh_frequency_scale_multiplies_the_pendulums_own_term():
    """``slosh_frequency_scale`` ``f`` (a campaign input; absent: 1) puts ``f^2 a / L_p``
    for the pendulum's own ``a / L_p`` (Eq. 80's first term), nothing else: the
    stiffness grows by ``(f^2 - 1) U0dot / L_p`` (each number in the book's units) on
    the pendulum's diagonal alone; ``--set slosh_frequency_scale=f`` reaches it."""
    from fem.flight.databook.plant import number_at, set_values

    data = yaml.safe_load((EXAMPLES / "cr826-slosh.yaml").read_text())
    data["flight_points"][0]["slosh"] = data["flight_points"][0]["slosh"][:1]
    assert number_at(data, "slosh_frequency_scale") == 1.0
    base = DataBook(databook_spec(data))
    scaled = DataBook(databook_spec(set_values(data, {"slosh_frequency_scale": 1.3})))
    at = base.points[:1]
    K0, K1 = (b.matrices(b.numbers(at)).K[0].numpy() for b in (base, scaled))
    j = base.size - 1  # the pendulum
    length = base.numbers(at)["slosh_length"][0, 0]  # SI: the book converted
    a = base.numbers(at)["axial_acceleration"][0]
    change = np.zeros_like(K0)
    change[j, j] = (1.3**2 - 1) * a / length
    np.testing.assert_allclose(K1 - K0, change, atol=1e-12 * np.abs(K0).max())
    assert change[j, j] == pytest.approx((1.3**2 - 1) * U0DOT / L_P, rel=1e-6)
    with pytest.raises(InputError, match="slosh_frequency_scale"):
        databook_spec({**data, "slosh_frequency_scale": -1.0})


def eqs_74_76(s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """CR-826's Eqs. (74)-(76) for the 72 s vehicle with both pendulums of A.2 and its
    aerodynamics (``alpha = theta``, Eq. 73), written out here in the book's US units
    from the file's numbers: coordinates ``[theta, Gamma_1, Gamma_2]``, ``x'' = K x + b
    delta``. The roots of ``det(s^2 - K)`` (`6`) and ``theta / delta`` at ``s``."""
    L_a, l_a = 198000.0, 34.1
    m_p, L, hinge = np.array([388.0, 280.0]), np.array([2.73, 2.75]), np.array([5.56, -20.62])
    mu_c, mu_alpha = T_C * L_C / INERTIA, L_a * l_a / INERTIA
    mu_p = m_p * hinge * U0DOT / INERTIA  # Eq. (76)
    K, b = np.zeros((3, 3)), np.zeros(3)
    K[0, 0], K[0, 1:], b[0] = mu_alpha, -mu_p, mu_c  # Eq. (74)
    for i in range(2):  # Eq. (75), from Eqs. (70)-(72): the moment's sum inside (l - L) / I
        arm = (hinge[i] - L[i]) / INERTIA
        b[1 + i] = (-T_C / M0 + arm * T_C * L_C) / L[i]
        K[1 + i, 0] = (L_a / M0 + arm * L_a * l_a) / L[i]
        K[1 + i, 1:] = (-m_p * U0DOT / M0 - arm * m_p * hinge * U0DOT) / L[i]
        K[1 + i, 1 + i] -= U0DOT / L[i]
    A = np.block([[np.zeros((3, 3)), np.eye(3)], [K, np.zeros((3, 3))]])
    B = np.concatenate([np.zeros(3), b])
    theta = np.array([np.linalg.solve(x * np.eye(6) - A, B)[0] for x in s])
    return np.linalg.eigvals(A), theta


def test_two_pendulums_with_aerodynamics_are_eqs_74_to_76():
    """Both pendulums of A.2 and the rigid body's aerodynamics (the example file as it
    is): lvstab's open-loop poles (the drift's two near the origin aside) are the roots
    of Eqs. (74)-(76) written out by hand, and its attitude reading per unit gimbal
    angle is the book's ``theta / delta`` with the sign of the file's ``delta:
    nose_up`` (lvstab's delta pitches the nose down), both to 1e-9 (the book's US units
    converted to SI and back: round-off). Every term shows: the pendulums' own
    aerodynamic ``L_alpha`` rows, their coupling through ``m_pj U0_dot`` and the
    moment, and the pitch's ``mu_pj``."""
    book = DataBook(databook_spec(yaml.safe_load((EXAMPLES / "cr826-slosh.yaml").read_text())))
    m, parts = book.loop_parts(book.points)
    poles = residues(m, parts).poles.numpy()[0]
    poles = poles[np.abs(poles) > 1e-3]
    s = np.array([0.5j, 2j, 5.1j, 7j, 20j])
    hand_poles, hand_theta = eqs_74_76(s)
    assert poles.size == hand_poles.size == 6
    for p in hand_poles:
        assert np.abs(poles - p).min() < 1e-9 * abs(p)
    np.testing.assert_allclose(plant(book, s), -hand_theta, rtol=1e-9)
