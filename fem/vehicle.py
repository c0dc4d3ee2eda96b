"""Vehicle definitions (YAML, ``docs/vehicle-format.md``) and their numerical model.

:func:`default_vehicle` is the paper's two-stage vehicle, built in as package data.
A :class:`Vehicle` gives the beam mesh, the propellant layout, the aerodynamic
geometry and the sized nozzle; flight states along a trajectory are built from it
by :mod:`fem.flight`.
"""

from dataclasses import dataclass
from functools import cached_property
from importlib import resources
from pathlib import Path
from typing import Literal

import numpy as np
import torch
import yaml
from pydantic import Field, model_validator

from fem.assembly import DTYPE, Properties, stationary_frequency
from fem.atmosphere import air
from fem.errors import InputError
from fem.mesh import Mesh, Segment
from fem.model_form import ModelForm, model_form
from fem.propulsion import Nozzle
from fem.schema import Strict, load_model, validate


def exactly_one(model: Strict, first: str, second: str) -> None:
    """Raise unless exactly one of the two fields is given."""
    if (getattr(model, first) is None) == (getattr(model, second) is None):
        raise ValueError(f"give exactly one of {first}, {second}")


class SegmentSpec(Strict):
    name: str
    length: float = Field(gt=0)
    elements: int = Field(ge=1)
    E_over_rho: float = Field(gt=0)
    I2_over_A: float = Field(gt=0)
    mass_per_length: float = Field(gt=0)
    radius: float | None = Field(None, gt=0)
    propellant_fraction: float = Field(0.0, ge=0, lt=1)


class NoseSpec(Strict):
    cone_length: float | None = Field(None, gt=0)
    half_angle_deg: float | None = Field(None, gt=0, lt=90)

    @model_validator(mode="after")
    def _one(self) -> "NoseSpec":
        exactly_one(self, "cone_length", "half_angle_deg")
        return self


class AeroSpec(Strict):
    reference_radius: float | None = Field(None, gt=0)


class MotorSpec(Strict):
    burning_segments: list[str] = Field(min_length=1)
    chamber_pressure: float = Field(gt=0)
    chamber_temperature: float = Field(gt=0)
    gamma: float = Field(gt=1)
    molar_mass: float = Field(gt=0)
    area_ratio: float = Field(gt=1)
    target_thrust: float | None = Field(None, gt=0)
    throat_area: float | None = Field(None, gt=0)
    port_area: float = Field(0.0, ge=0)

    @model_validator(mode="after")
    def _one(self) -> "MotorSpec":
        exactly_one(self, "target_thrust", "throat_area")
        return self


class DampingSpec(Strict):
    energy_loss_per_cycle: float | None = Field(None, ge=0)
    zeta: float | None = Field(None, ge=0)

    @model_validator(mode="after")
    def _one(self) -> "DampingSpec":
        exactly_one(self, "energy_loss_per_cycle", "zeta")
        return self


class FlightSpec(Strict):
    gravity: bool = False
    mach_reference: Literal["sea_level", "local"] = "sea_level"


class VehicleSpec(Strict):
    name: str = "vehicle"
    assumptions: list[str] = Field(default_factory=list)
    p: int = Field(3, ge=3, le=8)
    segments: list[SegmentSpec] = Field(min_length=1)
    nose: NoseSpec
    aerodynamics: AeroSpec = AeroSpec()
    motor: MotorSpec
    damping: DampingSpec = DampingSpec(energy_loss_per_cycle=0.05)
    flight: FlightSpec = FlightSpec()
    model: ModelForm = ModelForm()

    @model_validator(mode="after")
    def _burning_exist(self) -> "VehicleSpec":
        names = [s.name for s in self.segments]
        for name in self.motor.burning_segments:
            if name not in names:
                raise ValueError(f"motor.burning_segments: no segment named {name!r}; "
                                 f"segments: {', '.join(names)}")
        burning = [i for i, s in enumerate(self.segments) if s.name in self.motor.burning_segments]
        if burning != list(range(burning[0], burning[-1] + 1)):
            raise ValueError("motor.burning_segments: the burning segments must be contiguous")
        if not any(self.segments[i].propellant_fraction > 0 for i in burning):
            raise ValueError("motor.burning_segments: no propellant_fraction > 0 in them")
        return self


@dataclass(frozen=True)
class Vehicle:
    """The numerical model of a vehicle definition."""

    spec: VehicleSpec

    # -- structure --------------------------------------------------------------------
    @cached_property
    def mesh(self) -> Mesh:
        segments = []
        for s in self.spec.segments:
            EI = s.mass_per_length * s.E_over_rho * s.I2_over_A
            segments.append(Segment(s.length, s.elements, EI, s.mass_per_length,
                                    s.mass_per_length * s.I2_over_A, self._radius(s)))
        # the aerodynamic radius profile kinks at element centres: split the rule there
        return Mesh(tuple(segments), p=self.spec.p, nose="free", tail="free",
                    split_quadrature=True)

    @staticmethod
    def _radius(s: SegmentSpec) -> float:
        return s.radius if s.radius is not None else float(np.sqrt(2 * s.I2_over_A))

    def _per_element(self, values: list[float]) -> np.ndarray:
        return np.asarray(values, dtype=float)[self.mesh.segment_of]

    @cached_property
    def I2_over_A(self) -> np.ndarray:
        """`n_elem`: ``rhoI = rhoA I2/A`` at any propellant load."""
        return self._per_element([s.I2_over_A for s in self.spec.segments])

    @cached_property
    def rhoA0(self) -> np.ndarray:
        """Lift-off mass per length, structure plus propellant: `n_elem` (kg/m)."""
        return self.mesh.element_values("rhoA")

    @cached_property
    def propellant_per_length(self) -> np.ndarray:
        """Initial propellant per length: `n_elem` (kg/m), zero outside the motor."""
        burning = set(self.spec.motor.burning_segments)
        return self._per_element([s.mass_per_length * s.propellant_fraction
                                  if s.name in burning else 0.0 for s in self.spec.segments])

    @cached_property
    def burning(self) -> np.ndarray:
        """`n_elem` mask of the elements whose propellant burns."""
        return self.propellant_per_length > 0

    @property
    def burn_length(self) -> float:
        return float(self.mesh.lengths[self.burning].sum())

    @property
    def motor_front(self) -> float:
        """``l_1``: distance from the nose to the front of the motor (m)."""
        return float(self.mesh.x_nodes[self.motor_front_node])

    @property
    def motor_front_node(self) -> int:
        """Index of the node at ``l_1`` (the first burning element's first node)."""
        return int(np.flatnonzero(self.burning)[0])

    @property
    def model(self) -> ModelForm:
        """The model form (spec section 4) this vehicle's analyses use."""
        return self.spec.model

    def with_model(self, model: "ModelForm | str | dict | None") -> "Vehicle":
        """The same vehicle analysed under another model form (``None``: unchanged)."""
        if model is None:
            return self
        return Vehicle(self.spec.model_copy(update={"model": model_form(model)}))

    @property
    def mass(self) -> float:
        return float(np.sum(self.rhoA0 * self.mesh.lengths))

    @property
    def propellant_mass(self) -> float:
        return float(np.sum(self.propellant_per_length * self.mesh.lengths))

    @property
    def center_of_mass(self) -> float:
        centres = self.mesh.x_nodes[:-1] + self.mesh.lengths / 2
        return float(np.sum(self.rhoA0 * self.mesh.lengths * centres) / self.mass)

    def properties(self, stiffness_scale: np.ndarray, burned: np.ndarray,
                   mass_flow: np.ndarray) -> Properties:
        """Element properties of each state: `batch x n_elem`.

        ``stiffness_scale``, ``burned`` (propellant mass burned, kg) and ``mass_flow``
        (kg/s) are `batch`; propellant leaves the burning elements uniformly.
        """
        per_length = np.asarray(burned)[:, None] / self.burn_length * self.burning[None]
        rhoA = self.rhoA0[None] - per_length
        rhoA_dot = -np.asarray(mass_flow)[:, None] / self.burn_length * self.burning[None]
        t = lambda a: torch.as_tensor(a, dtype=DTYPE)  # noqa: E731
        EI = self.mesh.element_values("EI")[None] * np.asarray(stiffness_scale)[:, None]
        return Properties(t(EI), t(rhoA), t(rhoA * self.I2_over_A),
                          t(rhoA_dot), t(rhoA_dot * self.I2_over_A))

    @cached_property
    def omega1(self) -> float:
        """First elastic frequency (rad/s) at rest, undamped, lift-off mass, nominal EI."""
        return float(stationary_frequency(self.mesh, Properties.of_mesh(self.mesh))[0])

    @property
    def zeta(self) -> float:
        d = self.spec.damping
        return d.zeta if d.zeta is not None else d.energy_loss_per_cycle / (4 * np.pi)

    # -- aerodynamics -----------------------------------------------------------------
    @property
    def element_centres(self) -> np.ndarray:
        return self.mesh.x_nodes[:-1] + self.mesh.lengths / 2

    @property
    def element_radii(self) -> np.ndarray:
        return self.mesh.element_values("radius")

    @property
    def reference_area(self) -> float:
        r = self.spec.aerodynamics.reference_radius
        return float(np.pi * (r if r is not None else self.element_radii.max()) ** 2)

    @property
    def wetted_area(self) -> float:
        """Circumferential area ``sum 2 pi r L`` of the segments (m²)."""
        return float(np.sum(2 * np.pi * self.element_radii * self.mesh.lengths))

    @property
    def cone_half_angle_deg(self) -> float:
        nose = self.spec.nose
        if nose.half_angle_deg is not None:
            return nose.half_angle_deg
        x = self.mesh.x_nodes[:-1]
        after = np.flatnonzero(x >= nose.cone_length - 1e-9)
        if after.size == 0:
            raise InputError(f"nose.cone_length: expected less than the vehicle length "
                             f"{self.mesh.length:g} m, got {nose.cone_length!r}")
        return float(np.degrees(np.arctan(self.element_radii[after[0]] / nose.cone_length)))

    # -- motor ------------------------------------------------------------------------
    @cached_property
    def nozzle(self) -> Nozzle:
        m = self.spec.motor
        nozzle = Nozzle.from_molar_mass(m.chamber_temperature, m.gamma, m.molar_mass,
                                        m.throat_area or 1.0, m.area_ratio)
        if m.target_thrust is not None:
            nozzle = nozzle.sized_for(m.target_thrust, m.chamber_pressure,
                                      float(air(0.0).pressure))
        return nozzle

    @property
    def chamber_pressure(self) -> float:
        return self.spec.motor.chamber_pressure

    @property
    def port_area(self) -> float:
        return self.spec.motor.port_area

    def liftoff_thrust(self, chamber_pressure: float | None = None) -> float:
        p_c = self.chamber_pressure if chamber_pressure is None else chamber_pressure
        return float(self.nozzle.performance(p_c, float(air(0.0).pressure)).thrust)


def default_vehicle() -> Vehicle:
    """The built-in default: the paper's two-stage vehicle (spec section 7)."""
    text = resources.files("fem").joinpath("data/default_vehicle.yaml").read_text()
    return Vehicle(validate(VehicleSpec, yaml.safe_load(text), prefix="default vehicle: "))


def load_vehicle(path: str | Path | None) -> Vehicle:
    """A vehicle file, or the built-in default for ``None`` or ``"default"``."""
    if path is None or str(path) == "default":
        return default_vehicle()
    return Vehicle(load_model(VehicleSpec, path))
