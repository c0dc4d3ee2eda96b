"""ICAO standard atmosphere from the ``ambiance`` package, vectorised over altitude.

``ambiance`` is evaluated once on a 10 m grid over its whole range and interpolated
linearly: the interpolation error is at most 1.3e-5 relative (at the layer kinks
aloft; the tests compare with ambiance itself), and a call costs microseconds
instead of building ambiance objects in the trajectory integrator's inner loop.
"""

from dataclasses import dataclass
from functools import cache

import numpy as np
from ambiance import Atmosphere

from lvstab.errors import InputError

H_MIN, H_MAX = -5000.0, 81000.0
STEP = 10.0
SEA_LEVEL_SPEED_OF_SOUND = float(Atmosphere(0.0).speed_of_sound[0])  # c_0, 340.294 m/s


@dataclass(frozen=True)
class AirState:
    """Air at altitudes ``h`` (m): each array has the shape of ``h``."""

    density: np.ndarray
    pressure: np.ndarray
    speed_of_sound: np.ndarray
    viscosity: np.ndarray


@cache
def _table() -> tuple[np.ndarray, np.ndarray]:
    h = np.arange(H_MIN, H_MAX + STEP / 2, STEP)
    a = Atmosphere(h)
    values = np.stack([a.density, a.pressure, a.speed_of_sound, a.dynamic_viscosity])
    return h, values


def air(h: np.ndarray | float) -> AirState:
    """Density (kg/m³), pressure (Pa), speed of sound (m/s), dynamic viscosity (Pa s)."""
    h = np.asarray(h, dtype=float)
    if np.any(~np.isfinite(h)) or np.any((h < H_MIN) | (h > H_MAX)):
        raise InputError(f"altitude: expected {H_MIN:g}..{H_MAX:g} m, got "
                         f"{np.min(h):g}..{np.max(h):g} m")
    grid, values = _table()
    out = [np.interp(h, grid, v) for v in values]
    return AirState(*out)
