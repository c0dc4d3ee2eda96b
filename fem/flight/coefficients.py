"""How the uncertain inputs enter the model's coefficients: each rule stated once.

The named uncertain parameter ``stiffness_scale`` ``s`` multiplies the bending
stiffness, ``EI = s EI_0`` (:func:`scaled_stiffness`); the mass is unchanged, so the
undamped vehicle's first frequency at rest, which sets the stiffness-proportional
damping ``C_s = 2 zeta / omega_1 K_E``, is ``omega_1 sqrt(s)``
(:func:`damping_frequency`). The reduced route sums the spatial parts of ``K_E`` and
``C_s`` at ``s = 1`` with weights: ``s`` and :func:`damping_weight`, the same two
rules multiplied out. A vehicle path or a stiffness field changes ``EI_0`` and
``omega_1`` themselves (a sample's own vehicle, :mod:`fem.flight.variants`), and the
scale still applies on top; the field multiplies ``EI_0`` by ``exp(log_stiffness)``
element by element (:func:`field_stiffness`).

The normal-force scale multiplies the aerodynamic normal force, linear in it
(:func:`scaled_normal_force`): its slope ``dC_N/dalpha`` in the full route, the
per-state weights of the slope's parts in the reduced one.
"""

import numpy as np


def scaled_stiffness(EI, scale):
    """``EI`` times the stiffness scale (shapes broadcast: ``scale`` `n x 1` for ``EI``
    `n x n_elem`)."""
    return EI * scale


def field_stiffness(EI0, log_stiffness):
    """``EI_0 exp(g)`` of a lognormal stiffness field's values ``g`` (`n x n_elem`); a
    non-finite value leaves its element as it is (its sample is refused elsewhere)."""
    return EI0 * np.exp(np.where(np.isfinite(log_stiffness), log_stiffness, 0.0))


def damping_frequency(omega1, scale):
    """``omega_1`` of the stiffness-scaled vehicle: ``omega_1 sqrt(s)`` (``K_E`` linear
    in ``EI``, the mass unchanged)."""
    return omega1 * np.sqrt(scale)


def damping_weight(zeta, omega1, scale):
    """The weight of ``K_E0``'s damping part in the reduced route: ``C_s = 2 zeta /
    (omega_1 sqrt(s)) s K_E0 = 2 zeta sqrt(s) / omega_1 K_E0``."""
    return 2 * zeta * np.sqrt(scale) / omega1


def scaled_normal_force(value, scale):
    """The normal force's slope (full route) or its parts' weights (reduced route) times
    the normal-force scale."""
    return value * scale
