"""The stiffness scale's two rules (fem.flight.coefficients), and that they are the
physics: the reduced route's damping weight is the full route's damping multiplied out,
and the first frequency at rest of a scaled vehicle is ``omega_1 sqrt(s)``."""

import numpy as np
import pytest

from fem.flight.coefficients import (
    damping_frequency,
    damping_weight,
    field_stiffness,
    scaled_stiffness,
)
from fem.flight.parameters import Parameters
from fem.flight.states import vehicle_summary
from fem.flight.vehicle import default_vehicle


def test_the_reduced_damping_weight_is_the_full_damping_multiplied_out():
    """``C_s = 2 zeta / omega_1(s) K_E(s)`` with ``K_E(s) = s K_E0``: the weight of
    ``K_E0`` is the reduced route's, to a few units of round-off."""
    zeta, omega1 = 0.02, 70.0
    s = np.array([0.8, 1.0, 1.3])
    full = 2 * zeta / damping_frequency(omega1, s) * scaled_stiffness(1.0, s)
    np.testing.assert_allclose(damping_weight(zeta, omega1, s), full, rtol=1e-15)


def test_the_first_frequency_at_rest_scales_with_the_root_of_the_stiffness():
    """The mass unchanged, ``K_E`` linear in ``EI``: the eigenvalues of ``K x = w^2 M x``
    scale with ``s``, the frequencies with ``sqrt(s)`` (eigen solution round-off 1e-12)."""
    v = default_vehicle()
    base = vehicle_summary(v).first_elastic_frequency
    for s in (0.81, 1.21):
        scaled = vehicle_summary(v, Parameters(stiffness_scale=[s])).first_elastic_frequency
        assert scaled == pytest.approx(damping_frequency(base, s), rel=1e-9)


def test_a_field_multiplies_each_element_by_the_exponential_of_its_value():
    """``EI_0 exp(g)`` element by element (a first-order ``1 + g`` is off by ``g^2 / 2``,
    5e-3 at ``g = 0.1``); a non-finite value leaves its element at ``EI_0``."""
    EI0 = np.array([[2.0e9, 3.0e9, 4.0e9]])
    g = np.array([[0.1, -0.2, np.nan]])
    np.testing.assert_allclose(field_stiffness(EI0, g),
                               [[2.0e9 * np.exp(0.1), 3.0e9 * np.exp(-0.2), 4.0e9]], rtol=1e-15)
