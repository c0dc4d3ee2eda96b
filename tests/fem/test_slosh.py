"""The tank's equivalent mechanical model (fem.flight.definition.slosh) against the potential-flow
solution it comes from, integrated numerically: the lateral force and the moment about
the bottom that the liquid exerts on a tank moved sideways at a frequency, at three
fill levels, and the frequency parameter of the first antisymmetric mode."""

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.special import jv, jvp

from fem.flight.definition.slosh import cylinder, slosh_roots

R, RHO, A = 1.5, 1140.0, 25.0


def potential_flow(h: float, omega: float, modes: int) -> tuple[float, float]:
    """``F / (omega^2 X)`` and ``M / (omega^2 X)`` (moment about the bottom's centre)
    of the liquid on a tank moved sideways by ``X e^{i omega t}``, from the velocity
    potential ``i omega X cos(theta) [r + sum A_n J_1(xi_n r / R) cosh(xi_n z / R)]``
    with ``modes`` modes, the pressure ``-rho Phi_t`` integrated over the wall and the
    bottom by quadrature (the expansion of ``r`` in ``J_1(xi_n r / R)`` by quadrature
    too)."""
    xi = slosh_roots(modes)
    b = np.array([quad(lambda r, k=k: r * r * jv(1, k * r / R), 0, R, epsabs=0, epsrel=1e-12)[0]
                  / quad(lambda r, k=k: r * jv(1, k * r / R) ** 2, 0, R, epsabs=0,
                         epsrel=1e-12)[0] for k in xi])
    w2 = A * xi / R * np.tanh(xi * h / R)
    # the free surface: -omega^2 (r + sum A J1 cosh) + a sum A J1 (xi/R) sinh = 0
    coef = omega**2 * b / (np.cosh(xi * h / R) * (w2 - omega**2))

    def wall(z: float) -> float:  # p / (rho omega^2 X cos theta) at r = R
        return R + float(np.sum(coef * jv(1, xi) * np.cosh(xi * z / R)))

    def bottom(r: float) -> float:  # at z = 0
        return r + float(np.sum(coef * jv(1, xi * r / R)))

    # the cos(theta)^2 integral is pi: force pi R int p dz; the bottom's moment pi int p r^2 dr
    force = RHO * np.pi * R * quad(wall, 0, h, epsabs=0, epsrel=1e-12)[0]
    moment = (RHO * np.pi * R * quad(lambda z: z * wall(z), 0, h, epsabs=0, epsrel=1e-12)[0]
              + RHO * np.pi * quad(lambda r: r * r * bottom(r), 0, R, epsabs=0, epsrel=1e-12)[0])
    return force, moment


def model(h: float, omega: float, modes: int) -> tuple[float, float]:
    """The same from the equivalent mechanical model: the fixed mass moves with the
    tank, each spring-mass answers ``u_n = omega_n^2 X / (omega_n^2 - omega^2)``."""
    s = cylinder(R, h, RHO, A, modes)
    gain = s.frequency**2 / (s.frequency**2 - omega**2)
    force = s.fixed_mass + np.sum(s.mass * gain)
    moment = s.fixed_mass * s.fixed_height + np.sum(s.mass * s.height * gain)
    return float(force), float(moment)


def test_the_first_antisymmetric_mode_has_the_tabulated_frequency_parameter():
    xi = slosh_roots(3)
    assert xi[0] == pytest.approx(1.8412, abs=1e-4)  # Abramson SP-106, Dodge 2000
    assert np.abs(jvp(1, xi)).max() < 1e-12
    s = cylinder(R, 2.0 * R, RHO, A, 1)
    assert s.frequency[0] ** 2 == pytest.approx(A * 1.84118378 / R * np.tanh(1.84118378 * 2),
                                                rel=1e-8)


@pytest.mark.parametrize("depth", [0.5 * R, 1.0 * R, 2.5 * R])  # three fill levels
@pytest.mark.parametrize("modes", [1, 3])
def test_model_force_and_moment_are_the_liquids_at_any_frequency(depth, modes):
    """Between and beyond the modes' frequencies, with the slow limit: the model with
    ``modes`` modes against the potential with as many (the quadratures to 1e-12)."""
    w1 = float(cylinder(R, depth, RHO, A, 1).frequency[0])
    for omega in (1e-3 * w1, 0.6 * w1, 1.3 * w1, 2.7 * w1):
        want, got = potential_flow(depth, omega, modes), model(depth, omega, modes)
        assert got[0] == pytest.approx(want[0], rel=1e-9)
        assert got[1] == pytest.approx(want[1], rel=1e-9, abs=1e-9 * abs(want[0]) * R)


@pytest.mark.parametrize("depth", [0.5 * R, 1.0 * R, 2.5 * R])
def test_slosh_mass_fraction_and_station_at_three_fill_levels(depth):
    """The first mode's mass fraction and height above the bottom (the bottom's
    pressure in it) against the textbook forms with the tabulated root 1.8412 (to its
    four digits), and against the tank codes' rules, Housner's rounded constants (API
    650's convective mass ``0.230 (D/H) tanh(3.67 H/D)``: 0.230 where the series gives
    0.2272, 1.2 %; ACI 350.3's height ``1 - (cosh(3.68 H/D) - 2.01) / (3.68 H/D
    sinh(3.68 H/D))``), within their rounding; the bookkeeping exact."""
    s = cylinder(R, depth, RHO, A, 3)
    xi, x = 1.8412, 1.8412 * depth / R
    assert s.mass[0] / s.liquid == pytest.approx(
        2 * np.tanh(x) / (xi * (xi**2 - 1) * depth / R), rel=2e-4)
    assert s.height[0] == pytest.approx(depth - R / xi * (np.cosh(x) - 2) / np.sinh(x),
                                        rel=2e-4)
    ratio = depth / (2 * R)
    assert s.mass[0] / s.liquid == pytest.approx(0.230 / ratio * np.tanh(3.67 * ratio),
                                                 rel=0.015)
    y = 3.68 * ratio
    assert s.height[0] / depth == pytest.approx(1 - (np.cosh(y) - 2.01) / (y * np.sinh(y)),
                                                rel=0.01)
    assert s.fixed_mass + s.mass.sum() == pytest.approx(s.liquid, rel=1e-14)
    assert s.liquid == pytest.approx(RHO * np.pi * R**2 * depth, rel=1e-14)
    assert np.all(np.diff(s.frequency) > 0) and np.all(s.mass > 0)
