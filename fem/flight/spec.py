"""Vehicle files (YAML, ``docs/vehicle-format.md``) as validated specifications.

Plain data with no numerics, so that reading and checking a vehicle (a campaign's
``vehicle.yaml``) needs neither PyTorch nor the finite element model
(:class:`fem.flight.vehicle.Vehicle` builds that).
"""

from importlib import resources
from pathlib import Path
from typing import Literal

import yaml
from pydantic import Field, model_validator

from fem.flight.model_form import ModelForm
from lvstab.schema import Strict, load_model, validate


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
    # eq 33's cross-flow term, used only at a trim angle of attack (flight.alpha0_deg)
    crossflow_drag: float = Field(1.2, ge=0)  # C_dn, a circular cylinder in cross flow
    crossflow_factor: float = Field(0.68, ge=0, le=1)  # eta (Jorgensen 1973), l/d ~ 14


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
    alpha0_deg: float = Field(0.0, ge=-15, le=15)  # trim angle of attack (eq 33, 35)
    trajectory: Literal["vertical", "gravity_turn"] = "vertical"
    pitch_over_speed: float = Field(50.0, gt=0)  # m/s: the gravity turn starts here
    pitch_over_deg: float = Field(1.0, gt=0, lt=90)  # its initial flight-path angle

    @model_validator(mode="after")
    def _turn_needs_gravity(self) -> "FlightSpec":
        if self.trajectory == "gravity_turn" and not self.gravity:
            raise ValueError("trajectory: gravity_turn needs gravity: true")
        if self.trajectory == "gravity_turn" and self.alpha0_deg != 0:
            # at a trim angle the thrust's normal component and the trimmed normal force
            # turn the path at first order, and gravity meets the axis at gamma + alpha0:
            # not modelled yet, so never combined silently
            raise ValueError("alpha0_deg: a trim angle with trajectory: gravity_turn is not "
                             "modelled (the turn assumes zero angle of attack); use 0 or a "
                             "vertical trajectory")
        return self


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
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:  # segments are referred to by name (burning segments, parameter paths)
            raise ValueError(f"segments: names must be unique; {twice[0]!r} appears "
                             f"{names.count(twice[0])} times")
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



def default_vehicle_spec() -> VehicleSpec:
    """The built-in default: the paper's two-stage vehicle (spec section 7)."""
    text = resources.files("fem.flight").joinpath("data/default_vehicle.yaml").read_text()
    return validate(VehicleSpec, yaml.safe_load(text), prefix="default vehicle: ")


def load_vehicle_spec(path: str | Path | None) -> VehicleSpec:
    """A vehicle file, or the built-in default for ``None`` or ``"default"``."""
    if path is None or str(path) == "default":
        return default_vehicle_spec()
    return load_model(VehicleSpec, path)
