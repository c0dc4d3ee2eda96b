"""The numerical model of a vehicle definition (:mod:`fem.flight.definition.spec`).

:func:`default_vehicle` is the paper's two-stage vehicle, built in as package data.
A :class:`Vehicle` gives the beam mesh, the propellant layout, the aerodynamic
geometry and the sized nozzle; flight states along a trajectory are built from it
by :mod:`fem.flight.ascent.states`.
"""

from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from fem.assembly import Properties, stationary_frequency
from fem.flight.definition.aerodynamics import crossflow_slope, normal_force_slope
from fem.flight.definition.atmosphere import air
from fem.flight.definition.model_form import ModelForm, model_form
from fem.flight.definition.propulsion import Nozzle
from fem.flight.definition.spec import VehicleSpec, default_vehicle_spec, load_vehicle_spec
from fem.mesh import Mesh, PointMass, Segment
from lvstab.errors import InputError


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
                                    s.mass_per_length * s.I2_over_A, s.outer_radius))
        masses = tuple(PointMass(m.station, m.mass, m.inertia, m.name) for m in self.spec.masses)
        # the aerodynamic radius profile kinks at element centres: split the rule there
        return Mesh(tuple(segments), p=self.spec.p, nose="free", tail="free",
                    split_quadrature=True, point_masses=masses)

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

    # -- tanks ------------------------------------------------------------------------
    @cached_property
    def tanks(self) -> tuple:
        """The liquid tanks (:class:`fem.flight.definition.tanks.Tank`), in the file's order."""
        from fem.flight.definition.tanks import tanks_of

        return tanks_of(self)

    @cached_property
    def tank_values(self) -> dict[str, float]:
        """The tanks' numbers by path and lift-off liquids (``tanks.tank_values``)."""
        from fem.flight.definition.tanks import tank_values

        return tank_values(self.spec)

    @cached_property
    def tank_liquid(self) -> np.ndarray:
        """The tanks' lift-off liquid per length over their segments (kg/m, `n_elem`):
        part of :attr:`rhoA0`, not of the beam's mass (the tanks' models carry it)."""
        from fem.flight.definition.tanks import liquid_per_length

        return liquid_per_length(self, self.tank_values)

    @cached_property
    def beam_burn(self) -> np.ndarray:
        """The burn indicator of the beam's own propellant: ``u = [burning] / l_burn``
        (1/m, `n_elem`), zero over a ``drain: motor`` tank's segment (its propellant is
        the tank's liquid)."""
        u = self.burning / self.burn_length
        for tank in self.tanks:
            if tank.share:
                u[tank.elements] = 0.0
        return u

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
    def point_mass(self) -> float:
        """The point masses' sum (kg)."""
        return float(self.mesh.point_nodes[1].sum())

    @property
    def mass(self) -> float:
        """Lift-off mass: the segments' (structure and propellant) and the point masses'."""
        return float(np.sum(self.rhoA0 * self.mesh.lengths)) + self.point_mass

    @property
    def propellant_mass(self) -> float:
        return float(np.sum(self.propellant_per_length * self.mesh.lengths))

    @property
    def center_of_mass(self) -> float:
        centres = self.mesh.x_nodes[:-1] + self.mesh.lengths / 2
        nodes, mass, _ = self.mesh.point_nodes
        beam = self.rhoA0 - self.tank_liquid
        return float((np.sum(beam * self.mesh.lengths * centres)
                      + np.sum(mass * self.mesh.x_nodes[nodes]) + self.tank_moment()) / self.mass)

    def tank_moment(self) -> float:
        """``sum m_L x_L`` of the tanks' lift-off liquid columns (kg m from the nose),
        each at its centre ``x_b - h / 2``."""
        from fem.flight.definition.tanks import column_moment

        total = 0.0
        for tank in self.tanks:
            key = f"tanks/{tank.name}"
            column = self.tank_values[f"{key}/density"] * np.pi * self.tank_values[
                f"{key}/radius"] ** 2
            total += column_moment(tank.bottom, self.tank_values[f"{key}/liquid"], column)
        return total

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
    def alpha0(self) -> float:
        """The trim angle of attack (rad), ``flight.alpha0_deg``."""
        return float(np.radians(self.spec.flight.alpha0_deg))

    def aero_slope(self, radii: np.ndarray | None = None, alpha0: float | None = None
                   ) -> np.ndarray:
        """``dCN/dalpha / q`` per length at the quadrature points (`n_elem x n_quad`, m):
        slender body ``2 dS/dx`` plus, at a trim angle, eq 33's cross-flow term
        (:func:`fem.flight.definition.aerodynamics.crossflow_slope`); ``radii`` and ``alpha0``
        default to the vehicle's."""
        x = self.mesh.x_quad
        radii = self.element_radii if radii is None else radii
        alpha0 = self.alpha0 if alpha0 is None else alpha0
        slope = normal_force_slope(x, self.element_centres, radii)
        if alpha0 != 0:
            a = self.spec.aerodynamics
            slope = slope + crossflow_slope(x, self.element_centres, radii, alpha0,
                                            a.crossflow_factor, a.crossflow_drag)
        return slope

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
    return Vehicle(default_vehicle_spec())


def load_vehicle(path: str | Path | None) -> Vehicle:
    """A vehicle file, or a built-in one (``default``, also for ``None``, or
    ``default-controlled``)."""
    return Vehicle(load_vehicle_spec(path))
