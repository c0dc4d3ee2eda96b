"""Slender-body normal force, nose wave drag and skin friction (spec section 5)."""

import numpy as np


def radius_profile(x_centres: np.ndarray, radii: np.ndarray):
    """Aerodynamic radius ``r(x)``: linear from 0 at the tip through the element-centre
    radii, held beyond the last centre. Returns ``(r, dr/dx)`` as functions of ``x``.
    """
    xs = np.concatenate([[0.0], x_centres])
    rs = np.concatenate([[0.0], radii])
    slopes = np.diff(rs) / np.diff(xs)

    def r(x: np.ndarray) -> np.ndarray:
        return np.interp(x, xs, rs)

    def dr(x: np.ndarray) -> np.ndarray:
        index = np.searchsorted(xs, x, side="right") - 1
        inside = index < slopes.size
        return np.where(inside, slopes[np.clip(index, 0, slopes.size - 1)], 0.0)

    return r, dr


def normal_force_slope(x: np.ndarray, x_centres: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """Slender-body ``dCN/dalpha`` per unit length over ``q``: ``2 dS/dx = 4 pi r r'`` (m)."""
    r, dr = radius_profile(x_centres, radii)
    return 4 * np.pi * r(x) * dr(x)


def crossflow_slope(x: np.ndarray, x_centres: np.ndarray, radii: np.ndarray, alpha0: float,
                    eta: float, crossflow_drag: float) -> np.ndarray:
    """Eq 33's cross-flow term differentiated at the trim angle ``alpha0`` (rad): the
    normal force per length per radian over ``q``, ``2 eta C_dn |alpha0| d(x)`` with
    ``d = 2 r(x)`` the local diameter (m). Zero at ``alpha0 = 0``.

    Eq 33 writes the term ``eta C_dn alpha^2 d``, valid for ``alpha >= 0``; its physical
    form is ``eta C_dn alpha |alpha| d`` (the cross flow's drag opposes the cross flow),
    whose slope is even in the trim angle: a symmetric vehicle at ``-alpha0`` is the one
    at ``+alpha0`` seen from the other side."""
    r, _ = radius_profile(x_centres, radii)
    return 2.0 * eta * crossflow_drag * np.abs(alpha0) * 2.0 * r(x)


def nose_axial_coefficient(mach: np.ndarray, half_angle_deg: float) -> np.ndarray:
    """Cone wave drag ``C_A = (0.083 + 0.096 / M^2) (theta / 10)^1.69`` (eq 38, theta in
    degrees) for ``M > 1``, held at its ``M = 1`` value below so loads stay continuous.
    """
    m = np.maximum(np.asarray(mach, dtype=float), 1.0)
    return (0.083 + 0.096 / m**2) * (half_angle_deg / 10.0) ** 1.69


def skin_friction_coefficient(reynolds: np.ndarray) -> np.ndarray:
    """Turbulent ``C_Df = 0.427 / (log10 Re - 0.407)^2.64`` (eq 39); zero at ``Re = 0``."""
    re = np.asarray(reynolds, dtype=float)
    safe = np.maximum(re, 10.0)
    return np.where(re > 10.0, 0.427 / (np.log10(safe) - 0.407) ** 2.64, 0.0)
