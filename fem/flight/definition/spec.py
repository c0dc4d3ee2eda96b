"""Vehicle files (YAML, ``docs/vehicle-format.md``) as validated specifications.

Plain data with no numerics, so that reading and checking a vehicle (a campaign's
``vehicle.yaml``) needs neither PyTorch nor the finite element model
(:class:`fem.flight.definition.vehicle.Vehicle` builds that).
"""

from importlib import resources
from pathlib import Path
from typing import Literal

import numpy as np
import yaml
from pydantic import Field, model_validator

from fem.flight.definition.control_spec import STATIONS, ControlSpec
from fem.flight.definition.model_form import ModelForm
from fem.flight.definition.stick import StickSpec, stick_table
from lvstab.schema import Strict, load_model, read_yaml, validate


def exactly_one(model: Strict, first: str, second: str) -> None:
    """Raise unless exactly one of the two fields is given."""
    if (getattr(model, first) is None) == (getattr(model, second) is None):
        raise ValueError(f"give exactly one of {first}, {second}")


def unique_names(names: list[str], field: str) -> None:
    """Raise unless ``names`` (of a list the file refers to by name) are unique."""
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ValueError(f"{field}: names must be unique; {twice[0]!r} appears "
                         f"{names.count(twice[0])} times")


class SegmentSpec(Strict):
    name: str
    length: float = Field(gt=0)
    elements: int = Field(ge=1)
    E_over_rho: float = Field(gt=0)
    I2_over_A: float = Field(gt=0)
    mass_per_length: float = Field(gt=0)
    radius: float | None = Field(None, gt=0)
    propellant_fraction: float = Field(0.0, ge=0, lt=1)

    @property
    def outer_radius(self) -> float:
        """``radius``, or the thin-walled shell's ``sqrt(2 I2/A)`` where left out."""
        return self.radius if self.radius is not None else float(np.sqrt(2 * self.I2_over_A))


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


class PointMassSpec(Strict):
    """A rigid mass on the axis (engine, payload, ring, avionics) at a node of the mesh:
    ``station`` m from the nose, ``mass`` kg, ``inertia`` kg m^2 in pitch about its
    own centre. Its mass adds to the segments' (the vehicle's mass, centre of mass and
    inertia, the axial force behind it)."""

    name: str
    station: float = Field(ge=0)
    mass: float = Field(gt=0)
    inertia: float = Field(0.0, ge=0)
    offset: float = 0.0  # m off the axis: refused (the beam's masses are on its axis)

    @model_validator(mode="after")
    def _on_the_axis(self) -> "PointMassSpec":
        if self.offset != 0:
            raise ValueError("offset: a point mass off the axis is not modelled (its "
                             "lateral-axial coupling is not in the beam); give offset 0")
        return self


class TankSpec(Strict):
    """A liquid tank in a segment (docs/vehicle-format.md "Tanks"): a flat-bottomed
    cylinder of ``radius`` whose bottom is at ``bottom`` (m from the nose; default the
    segment's aft end: the thrust drives the liquid aft) and whose length is ``length``
    (default the segment's). Its liquid (``density``, kg/m^3) is part of the segment's
    mass: with ``drain: none`` a ``fill`` share of the tank's length at every flight
    state, taken out of the segment's ``mass_per_length``; with ``drain: motor`` the
    segment's propellant (a burning segment), draining with the burn (the fill follows);
    with ``drain: flow`` a ``fill`` at lift-off draining at its own ``flow`` (kg/s; the
    vehicle loses it too, and it must last to burnout).
    The slosh of its first ``modes`` antisymmetric modes, damped at ``damping`` (the
    baffles' ratio), is the equivalent mechanical model of :mod:`fem.flight.definition.slosh`."""

    name: str
    segment: str
    radius: float = Field(gt=0)
    density: float = Field(gt=0)
    fill: float | None = Field(None, gt=0, lt=1)  # 1 leaves no free surface to slosh
    drain: Literal["none", "motor", "flow"] = "none"
    flow: float | None = Field(None, gt=0)  # kg/s from lift-off, with drain: flow
    damping: float = Field(0.01, ge=0, lt=1)
    modes: int = Field(1, ge=1, le=3)
    bottom: float | None = Field(None, ge=0)
    length: float | None = Field(None, gt=0)

    @model_validator(mode="after")
    def _fill_or_motor(self) -> "TankSpec":
        if self.drain in ("none", "flow") and self.fill is None:
            raise ValueError("fill: expected the liquid's share of the tank's length, "
                             f"0 < fill < 1 (drain: {self.drain})")
        if (self.drain == "flow") != (self.flow is not None):
            raise ValueError("flow: expected kg/s (> 0) with drain: flow, and only then")
        if self.drain == "motor" and self.fill is not None:
            raise ValueError("fill: with drain: motor the fill follows from the segment's "
                             "propellant; leave fill out")
        return self


class VehicleSpec(Strict):
    name: str = "vehicle"
    assumptions: list[str] = Field(default_factory=list)
    p: int = Field(3, ge=3, le=8)
    segments: list[SegmentSpec] = Field(min_length=1)
    masses: list[PointMassSpec] = Field(default_factory=list)
    tanks: list[TankSpec] = Field(default_factory=list)

    @model_validator(mode="before")
    @classmethod
    def _stick_as_segments(cls, data: object) -> object:
        """A ``stick`` table becomes the ``segments`` it describes (one or the other)."""
        if not isinstance(data, dict) or "stick" not in data:
            return data
        if "segments" in data:
            raise ValueError("stick: give the structure as segments or as a stick table, "
                             "not both")
        data = dict(data)
        stick = StickSpec.model_validate(data.pop("stick"))
        return {**data, "segments": stick.segments()}
    nose: NoseSpec
    aerodynamics: AeroSpec = AeroSpec()
    motor: MotorSpec
    damping: DampingSpec = DampingSpec(energy_loss_per_cycle=0.05)
    flight: FlightSpec = FlightSpec()
    model: ModelForm = ModelForm()
    control: ControlSpec | None = None

    @property
    def length(self) -> float:
        """The vehicle's length (m): its segments'."""
        return float(sum(s.length for s in self.segments))

    @model_validator(mode="after")
    def _stations_on_the_vehicle(self) -> "VehicleSpec":
        length = self.length
        c = self.control
        for name in STATIONS:
            x = None if c is None else getattr(c, name)
            if x is not None and x > length * (1 + 1e-12):
                raise ValueError(f"control.{name}: expected a station 0..{length:g} m from "
                                 f"the nose (the vehicle's length), got {x:g}")
        return self

    @model_validator(mode="after")
    def _masses_at_nodes(self) -> "VehicleSpec":
        names = [m.name for m in self.masses]
        unique_names(names, "masses")  # referred to by name (the engine, parameter paths)
        nodes = np.concatenate([[0.0], np.cumsum(np.repeat(
            [s.length / s.elements for s in self.segments], [s.elements for s in self.segments]))])
        for m in self.masses:
            near = nodes[np.argsort(np.abs(nodes - m.station))[:2]]
            if abs(near[0] - m.station) > 1e-3:
                raise ValueError(f"masses.{m.name}.station: expected a node of the mesh (a "
                                 "segment end or element boundary; nearest "
                                 f"{near[0]:g}, {near[1]:g} m), got {m.station:g}")
        engine = None if self.control is None else self.control.engine.point_mass
        if engine is not None:
            if engine not in names:
                raise ValueError(f"control.engine.point_mass: no point mass named {engine!r}; "
                                 f"masses: {', '.join(names) or 'none'}")
            gimbal = self.control.gimbal_station
            gimbal = nodes[-1] if gimbal is None else gimbal
            if self.masses[names.index(engine)].station < gimbal - 1e-9:
                raise ValueError(f"control.engine.point_mass: {engine!r} lies ahead of the "
                                 f"gimbal ({gimbal:g} m); the nozzle hangs behind it")
        return self

    @model_validator(mode="after")
    def _tanks_fit(self) -> "VehicleSpec":
        unique_names([t.name for t in self.tanks], "tanks")
        segments = {s.name: i for i, s in enumerate(self.segments)}
        starts = np.concatenate([[0.0], np.cumsum([s.length for s in self.segments])])
        used: dict[str, str] = {}
        for t in self.tanks:
            where = f"tanks.{t.name}"
            if t.segment not in segments:
                raise ValueError(f"{where}.segment: no segment named {t.segment!r}; segments: "
                                 f"{', '.join(segments)}")
            if t.segment in used:
                raise ValueError(f"{where}.segment: {t.segment!r} already holds tank "
                                 f"{used[t.segment]!r} (one tank per segment)")
            used[t.segment] = t.name
            i = segments[t.segment]
            seg = self.segments[i]
            outer = seg.outer_radius
            if t.radius > outer * (1 + 1e-12):
                raise ValueError(f"{where}.radius: expected at most the segment's radius "
                                 f"{outer:g} m, got {t.radius:g}")
            bottom = starts[i + 1] if t.bottom is None else t.bottom
            length = seg.length if t.length is None else t.length
            if not (starts[i] - 1e-9 <= bottom - length and bottom <= starts[i + 1] + 1e-9):
                raise ValueError(f"{where}: the tank ({bottom - length:g} .. {bottom:g} m) "
                                 f"must lie in its segment ({starts[i]:g} .. "
                                 f"{starts[i + 1]:g} m)")
            volume = np.pi * t.radius**2 * length
            burning = t.segment in self.motor.burning_segments
            if t.drain == "motor":
                if not burning:
                    raise ValueError(f"{where}.drain: motor needs a burning segment; "
                                     f"{t.segment!r} is not in motor.burning_segments")
                liquid = seg.mass_per_length * seg.propellant_fraction * seg.length
                if liquid >= t.density * volume:
                    raise ValueError(f"{where}: the segment's propellant ({liquid:.6g} kg) "
                                     f"fills the tank ({t.density * volume:.6g} kg full): "
                                     "no free surface is left to slosh")
            else:
                liquid = t.density * volume * t.fill
                dry = seg.mass_per_length * seg.length * (1 - (seg.propellant_fraction
                                                              if burning else 0.0))
                if liquid >= dry:
                    raise ValueError(f"{where}.fill: the liquid ({liquid:.6g} kg) must be "
                                     f"less than the segment's mass without propellant "
                                     f"({dry:.6g} kg): it is part of it")
        return self

    @model_validator(mode="after")
    def _burning_exist(self) -> "VehicleSpec":
        names = [s.name for s in self.segments]
        unique_names(names, "segments")  # referred to by name (burning segments, paths)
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
    text = resources.files("fem.flight.definition").joinpath(
        "data/default_vehicle.yaml").read_text()
    return validate(VehicleSpec, yaml.safe_load(text), prefix="default vehicle: ")


def default_controlled_spec() -> VehicleSpec:
    """The built-in ``default-controlled``: the default vehicle with the attitude loop of
    ``data/default_control.yaml`` (docs/control.md)."""
    data = yaml.safe_load(resources.files("fem.flight.definition").joinpath(
        "data/default_vehicle.yaml").read_text())
    extra = yaml.safe_load(resources.files("fem.flight.definition").joinpath(
        "data/default_control.yaml").read_text())
    extra["assumptions"] = data["assumptions"][:-1] + extra["assumptions"]  # form replaced
    return validate(VehicleSpec, {**data, **extra}, prefix="default-controlled vehicle: ")


def default_liquid_spec() -> VehicleSpec:
    """The built-in ``default-liquid``: ``default-controlled`` with the liquid tank of
    ``data/default_liquid.yaml`` in stage 2 (docs/control.md "Slosh")."""
    data = default_controlled_spec().model_dump()
    extra = yaml.safe_load(resources.files("fem.flight.definition").joinpath(
        "data/default_liquid.yaml").read_text())
    extra["assumptions"] = data["assumptions"] + extra["assumptions"]
    return validate(VehicleSpec, {**data, **extra}, prefix="default-liquid vehicle: ")


BUILT_IN = {"default": default_vehicle_spec, "default-controlled": default_controlled_spec,
            "default-liquid": default_liquid_spec}


def load_vehicle_spec(path: str | Path | None) -> VehicleSpec:
    """A vehicle file, or a built-in one: ``default`` (also for ``None``),
    ``default-controlled`` or ``default-liquid``."""
    if path is None:
        return default_vehicle_spec()
    if str(path) in BUILT_IN:
        return BUILT_IN[str(path)]()
    data = read_yaml(path)
    if isinstance(data, dict) and isinstance(data.get("stick"), dict) \
            and "table" in data["stick"]:
        data = {**data, "stick": stick_table(data["stick"], Path(path).parent)}
    if not isinstance(data, dict):
        return load_model(VehicleSpec, path)  # its one-line error
    return validate(VehicleSpec, data, prefix=f"{path}: ")


