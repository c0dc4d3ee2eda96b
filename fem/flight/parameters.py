"""The uncertain parameters (spec section 10), by the names used everywhere.

``Parameters`` holds one value or one array (`n_samples`) per name; scalars broadcast.
"""

from dataclasses import dataclass, fields

import numpy as np

from lvstab.errors import InputError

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

    def resolved(self, chamber_pressure: float) -> "Parameters":
        """Arrays of one common length, the vehicle's chamber pressure filled in."""
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        if values["chamber_pressure"] is None:
            values["chamber_pressure"] = chamber_pressure
        arrays = {k: np.atleast_1d(np.asarray(v, dtype=float)) for k, v in values.items()}
        n = max(a.size for a in arrays.values())
        out = {}
        for name, a in arrays.items():
            if a.size not in (1, n):
                raise InputError(f"{name}: expected {n} values or one, got {a.size}")
            if not np.all(np.isfinite(a)) or np.any(a <= 0):
                raise InputError(f"{name}: expected finite numbers > 0, got {a.tolist()[:5]}")
            out[name] = np.broadcast_to(a, (n,)).copy()
        return Parameters(**out)

    def screened(self, chamber_pressure: float) -> tuple["Parameters", np.ndarray]:
        """:meth:`resolved` that keeps going past bad samples: the arrays with nominal
        values in place of the bad ones, and per sample the message of what is wrong
        (`n`, ``""`` where nothing is).
        """
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        if values["chamber_pressure"] is None:
            values["chamber_pressure"] = chamber_pressure
        arrays = {k: np.atleast_1d(np.asarray(v, dtype=float)) for k, v in values.items()}
        n = max(a.size for a in arrays.values())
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
        return Parameters(**out), messages

    @property
    def size(self) -> int:
        return int(np.atleast_1d(np.asarray(self.stiffness_scale)).size)

    def take(self, index) -> "Parameters":
        """The samples at ``index``; scalars (shared by all samples) stay as they are."""
        def pick(value):
            if value is None or np.ndim(value) == 0:
                return value
            return np.asarray(value)[index]
        return Parameters(**{f.name: pick(getattr(self, f.name)) for f in fields(self)})

    def as_dict(self) -> dict[str, np.ndarray]:
        return {f.name: getattr(self, f.name) for f in fields(self)}
