"""Ideal rocket nozzle (spec section 5, eqs 40-42 corrected).

Isentropic, frozen, one-dimensional flow of a perfect gas from chamber to exit;
the exit pressure follows from the area ratio on the supersonic branch. Vectorised
over chamber pressure and ambient pressure (numpy broadcasting).
"""

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.optimize import brentq

from lvstab.errors import InputError

UNIVERSAL_GAS_CONSTANT = 8314.462618  # J/(kmol K)


@dataclass(frozen=True)
class Nozzle:
    """Gas and geometry: ``T_c`` (K), ``gamma``, ``R`` (J/(kg K)), throat ``A_t`` (m²),
    area ratio ``eps = A_e / A_t``.
    """

    T_c: float
    gamma: float
    R: float
    A_t: float
    eps: float

    def __post_init__(self) -> None:
        checks = {"chamber_temperature": self.T_c > 0, "gamma": self.gamma > 1,
                  "gas_constant": self.R > 0, "throat_area": self.A_t > 0,
                  "area_ratio": self.eps > 1}
        for name, ok in checks.items():
            if not ok:
                allowed = "> 1" if name in ("gamma", "area_ratio") else "> 0"
                value = {"chamber_temperature": self.T_c, "gamma": self.gamma,
                         "gas_constant": self.R, "throat_area": self.A_t,
                         "area_ratio": self.eps}[name]
                raise InputError(f"motor.{name}: expected a number {allowed}, got {value!r}")

    @classmethod
    def from_molar_mass(cls, T_c: float, gamma: float, molar_mass: float, A_t: float,
                        eps: float) -> "Nozzle":
        """``molar_mass`` in kg/kmol."""
        return cls(T_c, gamma, UNIVERSAL_GAS_CONSTANT / molar_mass, A_t, eps)

    @property
    def A_e(self) -> float:
        return self.A_t * self.eps

    @property
    def exit_pressure_ratio(self) -> float:
        """``p_e / p_c`` on the supersonic branch for the area ratio ``eps``."""
        return exit_pressure_ratio(self.eps, self.gamma)

    def performance(self, p_c, p_a=0.0) -> "Performance":
        """Thrust and flow at chamber pressure ``p_c`` and ambient pressure ``p_a`` (Pa)."""
        return _performance(self.gamma, self.R, self.T_c, self.A_t, self.A_e,
                            self.exit_pressure_ratio, p_c, p_a)

    def sized_for(self, thrust: float, p_c: float, p_a: float) -> "Nozzle":
        """The same nozzle with the throat area that gives ``thrust`` at ``p_c``, ``p_a``.

        Thrust is linear in ``A_t`` at fixed ``eps``: ``f = A_t (p_c C_F,vac - p_a eps)``.
        """
        unit = Nozzle(self.T_c, self.gamma, self.R, 1.0, self.eps).performance(p_c, p_a)
        if not float(unit.thrust) > 0:
            raise InputError("motor.target_thrust: the nozzle gives no positive thrust at "
                             "this chamber pressure and ambient pressure")
        return Nozzle(self.T_c, self.gamma, self.R, thrust / float(unit.thrust), self.eps)


def _performance(g, R, T, A_t, A_e, ratio, p_c, p_a) -> "Performance":
    """Eqs 40-42 for gas ``g, R, T``, throat and exit areas and ``p_e / p_c = ratio``
    (numbers or arrays that broadcast with ``p_c``)."""
    p_c = np.asarray(p_c, dtype=float)
    V_e = np.sqrt(2 * g / (g - 1) * R * T * (1 - ratio ** ((g - 1) / g)))
    Gamma = np.sqrt(g) * (2 / (g + 1)) ** ((g + 1) / (2 * (g - 1)))
    mdot = p_c * A_t * Gamma / np.sqrt(R * T)
    p_e = ratio * p_c
    thrust = mdot * V_e + (p_e - np.asarray(p_a, dtype=float)) * A_e
    return Performance(thrust=thrust, mass_flow=mdot, exit_velocity=V_e * np.ones_like(p_c),
                       exit_pressure=p_e)


@dataclass(frozen=True)
class NozzleBatch:
    """The nozzles of `n` samples (each field `n`), as :class:`Nozzle` computes them."""

    T_c: np.ndarray
    gamma: np.ndarray
    R: np.ndarray
    A_t: np.ndarray
    eps: np.ndarray
    ratio: np.ndarray

    @classmethod
    def of(cls, nozzles: "list[Nozzle]") -> "NozzleBatch":
        """One batch of the ``nozzles``, in order (exit pressure ratios solved once each)."""
        ratios = {}
        for z in nozzles:
            ratios.setdefault((z.eps, z.gamma), None)
        ratios = {key: exit_pressure_ratio(*key) for key in ratios}
        return cls(*(np.array([getattr(z, f) for z in nozzles], dtype=float)
                     for f in ("T_c", "gamma", "R", "A_t", "eps")),
                   np.array([ratios[z.eps, z.gamma] for z in nozzles]))

    def take(self, index) -> "NozzleBatch":
        """The nozzles at ``index``."""
        return NozzleBatch(*(getattr(self, f)[index] for f in
                             ("T_c", "gamma", "R", "A_t", "eps", "ratio")))

    def performance(self, p_c, p_a=0.0, index=slice(None)) -> "Performance":
        """:meth:`Nozzle.performance` per sample; ``index`` picks and shapes the samples'
        fields to broadcast with ``p_c`` (default: all, `n`)."""
        f = {k: getattr(self, k)[index] for k in ("T_c", "gamma", "R", "A_t", "eps", "ratio")}
        return _performance(f["gamma"], f["R"], f["T_c"], f["A_t"], f["A_t"] * f["eps"],
                            f["ratio"], p_c, p_a)


@dataclass(frozen=True)
class Performance:
    """``thrust`` (N), ``mass_flow`` (kg/s), ``exit_velocity`` (m/s), ``exit_pressure`` (Pa)."""

    thrust: np.ndarray
    mass_flow: np.ndarray
    exit_velocity: np.ndarray
    exit_pressure: np.ndarray


def area_ratio(mach: float, gamma: float) -> float:
    """Isentropic ``A / A*`` at Mach ``mach``."""
    g = gamma
    return (1 / mach) * ((2 / (g + 1)) * (1 + (g - 1) / 2 * mach**2)) ** ((g + 1) / (2 * (g - 1)))


@lru_cache(maxsize=1024)
def exit_pressure_ratio(eps: float, gamma: float) -> float:
    """``p_e / p_c`` for area ratio ``eps > 1`` on the supersonic branch.

    Solved once per nozzle (``eps``, ``gamma``) and remembered: the trajectory asks for it
    at every step of its integration (a root search each time was a quarter of a
    single-row onset's time), and the same search gives the same number, so nothing else
    changes."""
    mach = brentq(lambda m: area_ratio(m, gamma) - eps, 1.0 + 1e-12, 100.0, xtol=1e-14)
    return (1 + (gamma - 1) / 2 * mach**2) ** (-gamma / (gamma - 1))


def area_ratio_for_pressure_ratio(ratio: float, gamma: float) -> float:
    """``eps`` that expands to ``p_e / p_c = ratio`` (an optimum nozzle for that ratio)."""
    mach = np.sqrt(2 / (gamma - 1) * (ratio ** (-(gamma - 1) / gamma) - 1))
    return area_ratio(float(mach), gamma)
