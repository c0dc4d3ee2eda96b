"""The uncertain parameters (spec section 10), by the names used everywhere.

``Parameters`` holds one value or one array (`n_samples`) per name; scalars broadcast.
Beside the five names, ``variants`` (:class:`fem.flight.ascent.variants.Variants`) changes
any numeric field of the vehicle file per sample, and a stiffness field; the onset
kernel turns them into ``fleet``, the per-sample vehicles.
"""

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from lvstab.errors import InputError

if TYPE_CHECKING:  # the variants need the finite element model; the names do not
    from fem.flight.ascent.variants import Fleet, Variants

NOMINAL = {
    "stiffness_scale": 1.0,  # multiplies EI of every segment
    "normal_force_scale": 1.0,  # multiplies the normal force slope distribution
    "nose_drag_scale": 1.0,  # multiplies the nose axial force coefficient C_A
    "friction_scale": 1.0,  # multiplies the skin friction coefficient C_Df
    "chamber_pressure": None,  # Pa; None: the vehicle's own (7e6 for the default)
}
NAMES = tuple(NOMINAL)


def nominal_values(chamber_pressure: float) -> dict[str, float]:
    """Every parameter at its nominal value, the vehicle's ``chamber_pressure`` filled in."""
    return {name: chamber_pressure if value is None else value
            for name, value in NOMINAL.items()}


@dataclass(frozen=True)
class Parameters:
    stiffness_scale: np.ndarray | float = 1.0
    normal_force_scale: np.ndarray | float = 1.0
    nose_drag_scale: np.ndarray | float = 1.0
    friction_scale: np.ndarray | float = 1.0
    chamber_pressure: np.ndarray | float | None = None
    variants: "Variants | None" = None
    fleet: "Fleet | None" = None

    def _arrays(self, chamber_pressure) -> tuple[dict[str, np.ndarray], int]:
        values = {name: getattr(self, name) for name in NAMES}
        if values["chamber_pressure"] is None:
            values["chamber_pressure"] = chamber_pressure
        arrays = {k: np.atleast_1d(np.asarray(v, dtype=float)) for k, v in values.items()}
        sizes = [a.size for a in arrays.values()]
        if self.variants is not None and self.variants.size is not None:
            sizes.append(self.variants.size)
        if self.fleet is not None:
            sizes.append(self.fleet.n)
        return arrays, max(sizes)

    def resolved(self, chamber_pressure: "float | np.ndarray") -> "Parameters":
        """Arrays of one common length, the vehicle's chamber pressure filled in."""
        arrays, n = self._arrays(chamber_pressure)
        out = {}
        for name, a in arrays.items():
            if a.size not in (1, n):
                raise InputError(f"{name}: expected {n} values or one, got {a.size}")
            if not np.all(np.isfinite(a)) or np.any(a <= 0):
                raise InputError(f"{name}: expected finite numbers > 0, got {a.tolist()[:5]}")
            out[name] = np.broadcast_to(a, (n,)).copy()
        return Parameters(**out, variants=self.variants, fleet=self.fleet)

    def screened(self, chamber_pressure: float) -> tuple["Parameters", np.ndarray]:
        """:meth:`resolved` that keeps going past bad samples: the arrays with nominal
        values in place of the bad ones, and per sample the message of what is wrong
        (`n`, ``""`` where nothing is).
        """
        arrays, n = self._arrays(chamber_pressure)
        messages = np.full(n, "", dtype=object)
        out = {}
        for name, a in arrays.items():
            if a.size not in (1, n):
                raise InputError(f"{name}: expected {n} values or one, got {a.size}")
            a = np.broadcast_to(a, (n,)).copy()
            bad = ~np.isfinite(a) | (a <= 0)
            for i in np.flatnonzero(bad & (messages == "")):
                messages[i] = f"{name}: expected a finite number > 0, got {a[i]!r}"
            nominal = chamber_pressure if name == "chamber_pressure" else NOMINAL[name]
            out[name] = np.where(bad, nominal, a)
        return Parameters(**out, variants=self.variants, fleet=self.fleet), messages

    def with_fleet(self, fleet: "Fleet") -> "Parameters":
        """The same parameters on the per-sample vehicles ``fleet``."""
        return replace(self, fleet=fleet)

    @property
    def size(self) -> int:
        return self._arrays(1.0)[1]

    def take(self, index) -> "Parameters":
        """The samples at ``index``; scalars (shared by all samples) stay as they are."""
        def pick(value):
            if value is None or np.ndim(value) == 0:
                return value
            return np.asarray(value)[index]
        return Parameters(**{name: pick(getattr(self, name)) for name in NAMES},
                          variants=None if self.variants is None else self.variants.take(index),
                          fleet=None if self.fleet is None else self.fleet.take(index))

    def as_dict(self) -> dict[str, np.ndarray]:
        """The five named parameters (not the variants)."""
        return {name: getattr(self, name) for name in NAMES}
