"""The motor's chamber pressure along the flight: ``p_c(M) / p_c`` against Mach
number, constant (the default) or tabulated (``--pc-profile``)."""

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from lvstab.errors import InputError

PressureProfile = Callable[[np.ndarray], np.ndarray]
"""Chamber pressure ratio ``p_c(M) / p_c`` against Mach number."""


def constant_pressure(mach: np.ndarray) -> np.ndarray:
    return np.ones_like(np.asarray(mach, dtype=float))


@dataclass(frozen=True)
class TabulatedProfile:
    """A piecewise-linear ``p_c(M) / p_c`` through ``(knots, ratio)``, held beyond its
    ends; the onset search adds the knots to its grid (where growth rates can peak).
    """

    knots: np.ndarray
    ratio: np.ndarray

    def __call__(self, mach: np.ndarray) -> np.ndarray:
        return np.interp(mach, self.knots, self.ratio)


def tabulated_profile(mach: list[float], ratio: list[float]) -> TabulatedProfile:
    """A piecewise-linear ``p_c(M) / p_c``, held beyond its ends."""
    m, r = np.asarray(mach, dtype=float), np.asarray(ratio, dtype=float)
    if m.size < 1 or m.size != r.size or np.any(np.diff(m) <= 0) or np.any(r <= 0) \
            or not np.all(np.isfinite(m) & np.isfinite(r)):
        raise InputError("pc-profile: expected increasing Mach numbers with positive ratios, "
                         f"got mach={m.tolist()}, ratio={r.tolist()}")
    return TabulatedProfile(m, r)
