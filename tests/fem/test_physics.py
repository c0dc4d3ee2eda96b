"""Atmosphere, nozzle and aerodynamics against their references."""

import numpy as np
import pytest
import torch
from ambiance import Atmosphere

from fem.assembly import Loads, Properties, assemble
from fem.flight.definition.aerodynamics import (
    normal_force_slope,
    nose_axial_coefficient,
    radius_profile,
    skin_friction_coefficient,
)
from fem.flight.definition.atmosphere import air
from fem.flight.definition.propulsion import (
    Nozzle,
    area_ratio_for_pressure_ratio,
    exit_pressure_ratio,
)
from fem.flight.definition.vehicle import default_vehicle
from lvstab.errors import InputError


def test_tabulated_atmosphere_matches_ambiance(rng):
    h = rng.uniform(-4000, 80000, 500)
    ref, got = Atmosphere(h), air(h)
    for want, have in ((ref.density, got.density), (ref.pressure, got.pressure),
                       (ref.speed_of_sound, got.speed_of_sound),
                       (ref.dynamic_viscosity, got.viscosity)):
        # fem/flight/definition/atmosphere.py: linear interpolation on a 10 m grid is within 1.3e-5
        np.testing.assert_allclose(have, want, rtol=2e-5)
    with pytest.raises(InputError, match="altitude: expected"):
        air(90000.0)


def test_sutton_example_3_3():
    """p1 = 2.068 MPa, T1 = 2800 K, k = 1.30, R = 355.4, p2 = p3 = 2549 Pa, F = 5000 N
    gives v2 = 2605 m/s, mdot = 1.919 kg/s, A_t = 13.88 cm^2, A2/A_t = 44.2 (4 digits)."""
    p1, p2 = 2.068e6, 2549.0
    eps = area_ratio_for_pressure_ratio(p2 / p1, 1.30)
    nozzle = Nozzle(2800.0, 1.30, 355.4, 1.0, eps).sized_for(5000.0, p1, p2)
    perf = nozzle.performance(p1, p2)
    # Sutton's figures have 3-4 digits: half a unit of the last is about 5e-4 relative
    assert eps == pytest.approx(44.2, rel=5e-4)
    assert nozzle.A_t * 1e4 == pytest.approx(13.88, rel=5e-4)
    assert float(perf.exit_velocity) == pytest.approx(2605, rel=5e-4)
    assert float(perf.mass_flow) == pytest.approx(1.919, rel=5e-4)
    assert float(perf.exit_pressure) == pytest.approx(p2, rel=1e-9)
    assert exit_pressure_ratio(eps, 1.30) == pytest.approx(p2 / p1, rel=1e-9)


def test_default_motor_gives_5140_kN_at_7_MPa_sea_level():
    v = default_vehicle()
    assert v.liftoff_thrust(7e6) == pytest.approx(5.14e6, rel=1e-12)  # sized for it: exact
    perf = v.nozzle.performance(7e6, 101325.0)
    assert v.nozzle.A_t == pytest.approx(0.4566, rel=2e-4)  # spec: about 0.4566 m^2
    assert float(perf.mass_flow) == pytest.approx(2006, rel=5e-4)  # about 2006 kg/s
    assert float(perf.exit_velocity) == pytest.approx(2521, rel=5e-4)  # about 2521 m/s
    # mass flow is proportional to chamber pressure, thrust in vacuum too
    twice = v.nozzle.performance(14e6, 0.0)
    once = v.nozzle.performance(7e6, 0.0)
    assert float(twice.mass_flow) == pytest.approx(2 * float(once.mass_flow), rel=1e-12)
    assert float(twice.thrust) == pytest.approx(2 * float(once.thrust), rel=1e-12)


def test_nose_drag_is_continuous_at_mach_one_and_falls_above():
    theta = 33.9
    below, at, above = nose_axial_coefficient(np.array([0.5, 1.0, 2.0]), theta)
    assert below == at == pytest.approx(0.179 * (theta / 10) ** 1.69)
    assert above == pytest.approx((0.083 + 0.096 / 4) * (theta / 10) ** 1.69)
    assert np.all(np.diff(nose_axial_coefficient(np.linspace(1, 3, 20), theta)) < 0)


def test_skin_friction_formula():
    re = np.array([1e6, 1e8])
    np.testing.assert_allclose(skin_friction_coefficient(re),
                               0.427 / (np.log10(re) - 0.407) ** 2.64)
    assert skin_friction_coefficient(np.array([0.0]))[0] == 0.0


def test_slender_body_normal_force_integrates_to_twice_the_base_area():
    """∫ 2 dS/dx dx = 2 S(x_end): the classical slender-body result."""
    v = default_vehicle()
    breaks = np.concatenate([[0.0], v.element_centres, [v.mesh.length]])
    xg, wg = np.polynomial.legendre.leggauss(2)  # r r' is linear on each piece: exact
    a, b = breaks[:-1, None], breaks[1:, None]
    x = (a + b) / 2 + (b - a) / 2 * xg[None]
    integral = np.sum((b - a) / 2 * wg[None] * normal_force_slope(x, v.element_centres,
                                                                   v.element_radii))
    r, _ = radius_profile(v.element_centres, v.element_radii)
    assert integral == pytest.approx(2 * np.pi * r(np.array([v.mesh.length]))[0] ** 2, rel=1e-12)
    beyond = np.linspace(v.element_centres[6], v.mesh.length, 50)[1:]
    assert np.all(normal_force_slope(beyond, v.element_centres, v.element_radii) == 0)


def test_nose_up_rotation_gets_an_upward_nose_force():
    """Spec section 3 check: K_AR makes the finless rigid body statically unstable."""
    v = default_vehicle()
    mesh = v.mesh
    x = mesh.x_quad
    dCN = torch.as_tensor(normal_force_slope(x, v.element_centres, v.element_radii))[None]
    K = assemble(mesh, Properties.of_mesh(mesh), Loads(dynamic_pressure=1e4, speed=300.0,
                 normal_force_slope=dCN), terms={"M_T", "K_AR"}).K[0].numpy()
    nodes = mesh.x_nodes
    rotation = np.zeros(mesh.ndof)  # nose up: w = -(x - x_cg) theta, theta = 1
    rotation[0::2][: nodes.size] = -(nodes - v.center_of_mass)
    rotation[1::2][: nodes.size] = -1.0
    force = -K @ rotation  # generalised force on the right-hand side
    translation = np.zeros(mesh.ndof)
    translation[0::2][: nodes.size] = 1.0
    lift = translation @ force
    # q 2 S theta, exact: the split rule integrates the kinked profile exactly
    assert lift == pytest.approx(1e4 * 2 * np.pi * v.element_radii[-1] ** 2, rel=1e-12)
    pitching = rotation @ force  # positive: the force feeds the rotation (unstable)
    assert pitching > 0
