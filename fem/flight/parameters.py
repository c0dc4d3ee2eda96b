"""The uncertain parameters (spec section 10), by the names used everywhere.

``Parameters`` holds one value or one array (`n_samples`) per name; scalars broadcast.
"""

from dataclasses import dataclass, fields, replace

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


def parse_set(items: list[str] | None) -> Parameters:
    """``["NAME=VALUE", ...]`` from ``--set``; unknown names and bad values are errors."""
    values: dict[str, float] = {}
    for item in items or []:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep or name not in NOMINAL:
            raise InputError(f"--set: expected NAME=VALUE with NAME one of {', '.join(NAMES)}, "
                             f"got {item!r}")
        try:
            value = float(text)
        except ValueError:
            raise InputError(f"--set {name}: expected a number, got {text!r}") from None
        if not (np.isfinite(value) and value > 0):
            raise InputError(f"--set {name}: expected a finite number > 0, got {text!r}")
        values[name] = value
    return replace(Parameters(), **values)
