"""The sloshing liquid of a flat-bottomed cylindrical tank as its equivalent mechanical
model (spring-mass), from the classical potential-flow solution.

A liquid of depth ``h`` in a rigid upright cylinder of radius ``R`` under an axial
acceleration ``a`` (the vehicle's sensed acceleration: the liquid's "gravity"), moved
laterally, has antisymmetric modes at the roots ``xi_n`` of ``J_1'(xi) = 0``
(1.8412, 5.3314, 8.5363; Abramson, NASA SP-106, 1966, ch. 2; Dodge, "The New Dynamic
Behavior of Liquids in Moving Containers", SwRI 2000, ch. 3)::

    omega_n^2 = (a xi_n / R) tanh(xi_n h / R)
    m_n / m_L = 2 tanh(xi_n h / R) / (xi_n (xi_n^2 - 1) h / R)
    h_n = h - (R / xi_n) (cosh(xi_n h / R) - 2) / sinh(xi_n h / R)

``m_L = rho pi R^2 h`` the liquid's mass, ``m_n`` the mass of mode ``n`` on a spring
``k_n = m_n omega_n^2`` at ``h_n`` above the bottom (the wall's and the bottom's
pressure both in its moment: the ``- 2`` is the bottom's, as in ACI 350.3's
convective height ``1 - (cosh(3.68 H/D) - 2.01) / (3.68 H/D sinh(3.68 H/D))``). The
rest is the fixed mass ``m_0 = m_L - sum m_n`` at ``h_0``, placed so that the model's
force and moment in a slow lateral motion are the liquid's:
``m_0 h_0 + sum m_n h_n = m_L (h / 2 + R^2 / (4 h))`` (the ``R^2 / 4h``: the bottom's
pressure again). Force and moment at every frequency are the liquid's with its first
``n`` modes (the tests integrate the pressure of the potential-flow solution).
The fixed liquid's own pitch inertia about its centre is left out.
"""

from dataclasses import dataclass

import numpy as np
from scipy.special import jnp_zeros

MAX_MODES = 3


def slosh_roots(modes: int = MAX_MODES) -> np.ndarray:
    """``xi_n``: the first ``modes`` roots of ``J_1'(xi) = 0`` (`modes`)."""
    return jnp_zeros(1, modes)


@dataclass(frozen=True)
class Slosh:
    """The equivalent mechanical model of tanks at flight states (each `... x modes`
    for the modes, `...` otherwise; SI): the liquid ``liquid``, its depth ``depth``,
    the modes' masses ``mass``, heights above the bottom ``height`` and frequencies
    ``frequency`` (rad/s), the fixed mass ``fixed_mass`` at ``fixed_height``."""

    liquid: np.ndarray
    depth: np.ndarray
    mass: np.ndarray
    height: np.ndarray
    frequency: np.ndarray
    fixed_mass: np.ndarray
    fixed_height: np.ndarray


def _cosh_minus_two_over_sinh(x: np.ndarray) -> np.ndarray:
    """``(cosh x - 2) / sinh x`` without overflow (``x > 0``)."""
    e = np.exp(-x)
    return (1 + e * e - 4 * e) / (1 - e * e)


def cylinder(radius, depth, density, acceleration, modes: int = 1) -> Slosh:
    """The model of ``modes`` modes (module docstring) for liquids of ``depth`` (m,
    > 0) in cylinders of ``radius`` (m) under ``acceleration`` (m/s^2, >= 0; 0 gives
    frequency 0); arrays broadcast together: `...`."""
    R, h, rho, a = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in
                                         (radius, depth, density, acceleration)))
    xi = slosh_roots(modes)
    x = xi * (h / R)[..., None]  # ... x modes
    liquid = rho * np.pi * R**2 * h
    mass = liquid[..., None] * 2 * np.tanh(x) / (xi * (xi**2 - 1) * (h / R)[..., None])
    height = h[..., None] - (R[..., None] / xi) * _cosh_minus_two_over_sinh(x)
    frequency = np.sqrt(np.clip(a, 0.0, None)[..., None] * xi / R[..., None] * np.tanh(x))
    fixed = liquid - mass.sum(-1)
    moment = liquid * (h / 2 + R**2 / (4 * h)) - (mass * height).sum(-1)
    return Slosh(liquid, h, mass, height, frequency, fixed, moment / fixed)
