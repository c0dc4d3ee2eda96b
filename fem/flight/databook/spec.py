"""Data-book vehicle files (docs/vehicle-format.md, "Data-book vehicles") as validated
specifications in SI units, the source's sign conventions mapped onto lvstab's.

lvstab's conventions: ``x`` aft from the nose, ``w`` lateral, the attitude ``theta(x) =
-w_x(x)``; a positive gimbal angle ``delta`` pitches the nose down (its thrust pushes
the tail towards ``+w``), so the rigid pitch is ``theta'' = mu_alpha theta - mu_c delta``
with ``mu_c > 0`` for a gimbal aft of the centre of mass; a bending mode ``phi`` with
generalised mass ``M`` is forced by ``T_c phi(x_g) delta`` and a sensor at ``x_s``
reads ``-phi'(x_s)`` per unit of its coordinate. A source states its own (``conventions``):

* ``delta``: ``nose_down`` (lvstab's) or ``nose_up`` (CR-826, Eq. 88: ``I theta'' = T_c
  l_c delta + ...``): a ``nose_up`` source's ``delta`` is ``-delta`` here;
* ``mode_force``: ``plus`` (``Q = +T_c phi(x_g) delta``) or ``minus`` (CR-826, Eq. 87:
  ``(s^2 + 2 zeta omega s + omega^2) q = -(T_c / M) delta``, ``phi(x_g) = 1``);
* ``slope``: ``w_x`` (the tabulated slope is ``dphi/dx``, lvstab's) or ``rotation``
  (the rotation a gyro reads per unit of the mode, CR-826 Eq. 89: ``theta_G = theta +
  sigma q``).

So the mode's gimbal displacement here is ``f d Y`` and its slope ``-r sigma`` (``f``,
``d``, ``r`` the signs: ``minus`` / ``nose_up`` / ``rotation`` give -1), and the loop sees
``T_c phi(x_g) phi'(x_s) / M = -f d r T_c Y sigma / M``; for CR-826 that is ``-T_c sigma
/ M``, which makes its tabulated ``A = 1 - T_c sigma / (M mu_c)`` (Appendix A.3).
"""

import itertools
from pathlib import Path
from typing import Literal

from pydantic import Field, model_validator

from fem.flight.databook.units import to_si
from fem.flight.definition.control_spec import (
    ActuatorSpec,
    DesignSpec,
    EngineSpec,
    FilterSpec,
    GainsSpec,
    GyroSpec,
    RequirementsSpec,
)
from lvstab.errors import InputError
from lvstab.schema import Strict, read_yaml, validate

#: each number's dimension (fem.flight.databook.units): converted to SI on reading
POINT_UNITS = {"time": "s", "mach": "-", "dynamic_pressure": "pressure", "mu_alpha": "1/s^2",
               "mu_c": "1/s^2", "thrust": "force", "inertia": "inertia",
               "arm_control": "length", "normal_force_slope": "force", "arm_alpha": "length",
               "mass": "mass", "axial_acceleration": "acceleration"}
SLOSH_UNITS = {"mass": "mass", "length": "length", "hinge": "length", "damping": "-"}
MODE_UNITS = {"frequency": "rad/s", "damping": "-", "generalised_mass": "mass",
              "gimbal_displacement": "-"}
PHYSICAL = ("inertia", "arm_control", "normal_force_slope", "arm_alpha")


class Conventions(Strict):
    """The source's sign conventions (module docstring); lvstab's by default."""

    delta: Literal["nose_down", "nose_up"] = "nose_down"
    mode_force: Literal["plus", "minus"] = "plus"
    slope: Literal["w_x", "rotation"] = "w_x"

    @property
    def displacement_sign(self) -> float:
        return (-1.0 if self.mode_force == "minus" else 1.0) * (
            -1.0 if self.delta == "nose_up" else 1.0)

    @property
    def slope_sign(self) -> float:
        return -1.0 if self.slope == "rotation" else 1.0


class ModeSpec(Strict):
    """A bending mode at a flight point: its shape is dimensionless (its coordinate
    carries the length), so the generalised mass is a mass and a slope 1/length."""

    frequency: float = Field(gt=0)  # rad/s
    damping: float = Field(0.0, ge=0, lt=1)
    generalised_mass: float = Field(gt=0)  # kg
    gimbal_displacement: float  # the shape at the gimbal
    slopes: dict[str, float] = Field(min_length=1)  # rad/m per unit shape, by station


class SloshSpec(Strict):
    """A propellant's first slosh mode as a pendulum (CR-826 Sec. 3.3.1.2, Appendix A.2):
    its ``mass`` ``m_p``, ``length`` ``L_p``, the ``hinge`` distance ``l_p`` from the
    centre of mass forward to the hinge (the mass hangs ``L_p`` aft of it under the
    thrust's acceleration), and its damping ratio."""

    mass: float = Field(gt=0)  # kg
    length: float = Field(gt=0)  # m
    hinge: float  # m, forward of the centre of mass positive
    damping: float = Field(0.0, ge=0, lt=1)


class FlightPointSpec(Strict):
    """One flight point: where it is (``time`` in s and/or ``mach``, optionally
    ``dynamic_pressure``; the book's axis is time when its first point has one), the
    rigid pitch (``mu_alpha`` and ``mu_c`` in 1/s^2, or the
    physical quantities: ``inertia`` about the centre of mass, the control ``thrust``
    ``T_c``, ``arm_control`` ``l_c`` from the centre of mass aft to the gimbal, the
    ``normal_force_slope`` ``L_alpha`` per radian and ``arm_alpha`` ``l_alpha`` from the
    centre of mass forward to the centre of pressure: ``mu_c = T_c l_c / I``, ``mu_alpha =
    L_alpha l_alpha / I``), and the bending modes (their gimbal force needs ``thrust``)."""

    time: float | None = Field(None, ge=0)
    mach: float | None = Field(None, ge=0)
    dynamic_pressure: float | None = Field(None, ge=0)
    mu_alpha: float | None = None
    mu_c: float | None = Field(None, gt=0)
    thrust: float | None = Field(None, gt=0)
    inertia: float | None = Field(None, gt=0)
    arm_control: float | None = Field(None, gt=0)
    normal_force_slope: float | None = Field(None, ge=0)
    arm_alpha: float | None = None
    mass: float | None = Field(None, gt=0)  # m_0, the vehicle's (slosh masses included)
    axial_acceleration: float | None = Field(None, gt=0)  # U0_dot, m/s^2
    modes: list[ModeSpec] = Field(default_factory=list)
    slosh: list[SloshSpec] = Field(default_factory=list)

    @model_validator(mode="after")
    def _rigid(self) -> "FlightPointSpec":
        if self.time is None and self.mach is None:
            raise ValueError("give time or mach (the flight point's place; with both, the "
                             "book's axis is time)")
        given = [n for n in PHYSICAL if getattr(self, n) is not None]
        if self.mu_alpha is not None or self.mu_c is not None:
            if self.mu_alpha is None or self.mu_c is None or given:
                raise ValueError("give mu_alpha and mu_c, or the physical quantities "
                                 f"{', '.join(PHYSICAL)} and thrust, not both")
        elif len(given) < len(PHYSICAL) or self.thrust is None:
            missing = [n for n in (*PHYSICAL, "thrust") if getattr(self, n) is None]
            raise ValueError(f"the rigid pitch needs mu_alpha and mu_c, or {', '.join(PHYSICAL)}"
                             f" and thrust (missing: {', '.join(missing)})")
        if self.modes and self.thrust is None:
            raise ValueError("thrust: the bending modes' gimbal force T_c phi(x_g) delta "
                             "needs the control thrust T_c")
        if self.slosh:
            need = ["inertia", "arm_control", "normal_force_slope", "arm_alpha", "thrust",
                    "mass", "axial_acceleration"]
            missing = [n for n in need if getattr(self, n) is None]
            if missing:
                raise ValueError(f"slosh: a pendulum's equations (CR-826 Eqs. 74-75) need "
                                 f"{', '.join(need)} (missing: {', '.join(missing)})")
        return self

    @property
    def mu(self) -> tuple[float, float]:
        """``(mu_alpha, mu_c)`` in 1/s^2."""
        if self.mu_c is not None:
            return float(self.mu_alpha), float(self.mu_c)
        return (self.normal_force_slope * self.arm_alpha / self.inertia,
                self.thrust * self.arm_control / self.inertia)


class BookControlSpec(Strict):
    """A data book's attitude loop (docs/control.md): the control block of a segment
    vehicle with its sensors named by the book's stations, and no nozzle inertia (a
    data book's gimbal force is ``T_c delta``)."""

    attitude_sensor: str
    rate_gyro: str
    rate_gyro_dynamics: GyroSpec | None = None
    actuator: ActuatorSpec = ActuatorSpec()
    delay: float = Field(0.0, ge=0)
    gains: Literal["scheduled"] | GainsSpec = "scheduled"
    design: DesignSpec = DesignSpec()
    gain_scale: float = Field(1.0, gt=0)
    filters: list[FilterSpec] = Field(default_factory=list)
    integral: float = Field(0.0, ge=0)
    requirements: RequirementsSpec = RequirementsSpec()

    @property
    def engine(self) -> EngineSpec:
        """No nozzle inertia: the book's gimbal force is the thrust's alone."""
        return EngineSpec()

    @model_validator(mode="after")
    def _tables(self) -> "BookControlSpec":
        if self.gains != "scheduled" and self.gains.mach is not None:
            raise ValueError("gains: a data book takes constant gains or 'scheduled' (no "
                             "Mach tables: its flight points may be by time)")
        return self


class DataBookSpec(Strict):
    kind: Literal["databook"]
    name: str = "data book"
    source: str = ""
    units: Literal["SI", "US"]
    conventions: Conventions = Conventions()
    assumptions: list[str] = Field(default_factory=list)
    stations: dict[str, float] = Field(default_factory=dict)  # m from the nose, for the record
    flight_points: list[FlightPointSpec] = Field(min_length=1)
    control: BookControlSpec | None = None
    # the pendulums' own frequencies times it (their a / L term times its square): the
    # slosh frequency's uncertainty as one number, a campaign input
    slosh_frequency_scale: float = Field(1.0, gt=0)

    @model_validator(mode="after")
    def _consistent(self) -> "DataBookSpec":
        points = self.flight_points
        axis = "time" if points[0].time is not None else "mach"
        values = [getattr(p, axis) for p in points]
        if any(v is None for v in values):
            raise ValueError(f"flight_points: every point by {axis}, as the first one")
        if any(b <= a for a, b in itertools.pairwise(values)):
            raise ValueError(f"flight_points: {axis} must be strictly ascending")
        counts = {len(p.modes) for p in points}
        if len(counts) > 1:
            raise ValueError("flight_points: every point must give the same number of "
                             f"bending modes (got {sorted(counts)})")
        counts = {len(p.slosh) for p in points}
        if len(counts) > 1:
            raise ValueError("flight_points: every point must give the same number of "
                             f"slosh modes (got {sorted(counts)})")
        if self.control is not None:
            for i, p in enumerate(points):
                for j, m in enumerate(p.modes):
                    for which in ("attitude_sensor", "rate_gyro"):
                        name = getattr(self.control, which)
                        if name not in m.slopes:
                            raise ValueError(
                                f"control.{which}: station {name!r} has no slope in "
                                f"flight_points.{i}.modes.{j}.slopes (stations: "
                                f"{', '.join(m.slopes)})")
        return self

    @property
    def axis(self) -> str:
        """``time`` or ``mach``: what the flight points are given by."""
        return "time" if self.flight_points[0].time is not None else "mach"


def to_si_data(data: dict, where: str = "") -> dict:
    """The raw file ``data`` with every number in SI (:mod:`fem.flight.databook.units`);
    shapes the schema will refuse are left for it to name."""
    units = data.get("units")
    if units not in ("SI", "US") or not isinstance(data.get("flight_points"), list):
        return data  # the schema names the field
    out = dict(data)
    points = []
    for i, p in enumerate(data["flight_points"]):
        if not isinstance(p, dict):
            points.append(p)
            continue
        q = dict(p)
        for name, dim in POINT_UNITS.items():
            if name in q and q[name] is not None:
                q[name] = to_si(q[name], dim, units, f"{where}flight_points.{i}.{name}")
        if isinstance(q.get("modes"), list):
            modes = []
            for j, m in enumerate(q["modes"]):
                if isinstance(m, dict):
                    m = dict(m)
                    at = f"{where}flight_points.{i}.modes.{j}"
                    for name, dim in MODE_UNITS.items():
                        if name in m and m[name] is not None:
                            m[name] = to_si(m[name], dim, units, f"{at}.{name}")
                    if isinstance(m.get("slopes"), dict):
                        m["slopes"] = {k: to_si(v, "slope", units, f"{at}.slopes.{k}")
                                       for k, v in m["slopes"].items()}
                modes.append(m)
            q["modes"] = modes
        if isinstance(q.get("slosh"), list):
            q["slosh"] = [{k: (to_si(v, SLOSH_UNITS[k], units,
                                     f"{where}flight_points.{i}.slosh.{j}.{k}")
                               if k in SLOSH_UNITS and v is not None else v)
                           for k, v in m.items()} if isinstance(m, dict) else m
                          for j, m in enumerate(q["slosh"])]
        points.append(q)
    out["flight_points"] = points
    return out


def is_databook(data) -> bool:
    """Whether parsed YAML ``data`` is a data-book vehicle (``kind: databook``)."""
    return isinstance(data, dict) and data.get("kind") == "databook"


def databook_spec(data: dict, where: str = "") -> DataBookSpec:
    """A validated :class:`DataBookSpec` (SI) from parsed YAML; one-line errors."""
    return validate(DataBookSpec, to_si_data(data, where), prefix=where)


def load_databook(path: str | Path) -> DataBookSpec:
    """Read, convert and validate a data-book file."""
    data = read_yaml(path)
    if not is_databook(data):
        raise InputError(f"{path}: not a data-book vehicle (expected kind: databook)")
    return databook_spec(data, f"{path}: ")
