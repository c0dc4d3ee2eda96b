"""The vehicle file's ``control`` block (docs/control.md) as validated specifications:
the actuator, the rate gyro's dynamics, the filters, the gains (given or scheduled by
the design rule), the nozzle ("tail wags dog") and the margins' requirements.
"""

from typing import Literal

from pydantic import Field, model_validator

from lvstab.schema import Strict


class ActuatorSpec(Strict):
    """The gimbal's servo: ``omega^2 / (s^2 + 2 zeta omega s + omega^2)`` (``order: 2``)
    or ``omega / (s + omega)`` (``order: 1``, CR-826's ``K_c / (s + K_c)``; no zeta)."""

    order: Literal[1, 2] = 2
    omega: float = Field(50.0, gt=0)  # rad/s
    zeta: float = Field(0.7, gt=0)


class GyroSpec(Strict):
    """The rate gyro's own dynamics: ``omega^2 / (s^2 + 2 zeta omega s + omega^2)`` on
    the rate it reads (the attitude sensor's reading unfiltered)."""

    omega: float = Field(gt=0)  # rad/s
    zeta: float = Field(0.7, gt=0)


class FilterSpec(Strict):
    """A low-pass ``w^2 / (s^2 + 2 zeta w s + w^2)``, a notch ``(s^2 + 2 zeta_zero w s
    + w^2) / (s^2 + 2 zeta_pole w s + w^2)``, a first-order lag ``1 / (tau s + 1)`` or
    a lead ``(s / omega_zero + 1) / (s / omega_pole + 1)`` (phase lead between the
    corners where ``omega_zero < omega_pole``, a lag-lead otherwise; unit gain at zero
    frequency); all stable (damping > 0 in the poles, tau > 0, corners > 0)."""

    type: Literal["lowpass", "notch", "lag", "lead"]
    omega: float | None = Field(None, gt=0)  # rad/s: lowpass, notch
    zeta: float | None = Field(None, gt=0)  # lowpass
    zeta_zero: float | None = Field(None, ge=0)  # notch
    zeta_pole: float | None = Field(None, gt=0)  # notch
    tau: float | None = Field(None, gt=0)  # s: lag
    omega_zero: float | None = Field(None, gt=0)  # rad/s: lead
    omega_pole: float | None = Field(None, gt=0)  # rad/s: lead

    @model_validator(mode="after")
    def _fields_of_type(self) -> "FilterSpec":
        others = ("omega", "zeta", "zeta_zero", "zeta_pole", "tau")
        if self.type == "lead":
            if self.omega_zero is None or self.omega_pole is None or any(
                    getattr(self, n) is not None for n in others):
                raise ValueError("a lead filter takes omega_zero and omega_pole (> 0, rad/s)")
            return self
        if self.omega_zero is not None or self.omega_pole is not None:
            raise ValueError(f"a {self.type} filter takes no omega_zero or omega_pole")
        if self.type == "lag":
            if self.tau is None or any(getattr(self, n) is not None for n in
                                       ("omega", "zeta", "zeta_zero", "zeta_pole")):
                raise ValueError("a lag filter takes tau (> 0, s) only")
            return self
        if self.omega is None or self.tau is not None:
            raise ValueError(f"a {self.type} filter takes omega (> 0, rad/s), not tau")
        if self.type == "lowpass" and (self.zeta is None or self.zeta_zero is not None
                                       or self.zeta_pole is not None):
            raise ValueError("a lowpass filter takes omega and zeta (> 0)")
        if self.type == "notch" and (self.zeta is not None or self.zeta_zero is None
                                     or self.zeta_pole is None):
            raise ValueError("a notch filter takes omega, zeta_zero (>= 0) and zeta_pole (> 0)")
        return self


class GainsSpec(Strict):
    """PD gains given: constants, or tables against Mach (``mach`` ascending, ``K_p``
    and ``K_d`` of its length; linear between, held beyond)."""

    K_p: float | list[float]
    K_d: float | list[float]
    mach: list[float] | None = None

    @model_validator(mode="after")
    def _tables(self) -> "GainsSpec":
        tables = [isinstance(v, list) for v in (self.K_p, self.K_d)]
        if any(tables) or self.mach is not None:
            if self.mach is None or not all(tables):
                raise ValueError("gain tables take mach, K_p and K_d as lists of one length")
            if not (len(self.mach) == len(self.K_p) == len(self.K_d) >= 1):
                raise ValueError("gain tables: mach, K_p and K_d must have one length")
            if any(b <= a for a, b in zip(self.mach, self.mach[1:], strict=False)):
                raise ValueError("gain tables: mach must be strictly ascending")
        return self


class DesignSpec(Strict):
    """The scheduled gains' target: the rigid pitch pair at ``omega_c``, ``zeta_c``;
    ``omega_c`` left out: ``max(minimum, factor sqrt(max(-k / J, 0)))`` at each state
    (the spec's rule: ``minimum`` 2 rad/s, ``factor`` 1.5)."""

    omega_c: float | None = Field(None, gt=0)  # rad/s
    zeta_c: float = Field(0.7, gt=0, lt=1)
    factor: float = Field(1.5, gt=0)
    minimum: float = Field(2.0, gt=0)  # rad/s


class EngineSpec(Strict):
    mass: float = Field(0.0, ge=0)  # kg, the nozzle's (part of the segments' mass)
    arm: float = Field(0.0, ge=0)  # m, its centre behind the gimbal
    inertia: float = Field(0.0, ge=0)  # kg m^2, about its centre
    # or the nozzle is one of the vehicle's point masses (masses: by name): its mass and
    # inertia, its arm the mass's station behind the gimbal
    point_mass: str | None = None

    @model_validator(mode="after")
    def _one_way(self) -> "EngineSpec":
        if self.point_mass is not None and (self.mass or self.arm or self.inertia):
            raise ValueError("engine.point_mass: the nozzle's mass, arm and inertia come from "
                             "the point mass; leave engine.mass, arm and inertia out")
        return self


class RequirementsSpec(Strict):
    rigid_gain_db: float = Field(6.0, gt=0)
    rigid_phase_deg: float = Field(30.0, gt=0, lt=180)
    bending_gain_db: float = Field(6.0, gt=0)
    bending_phase_deg: float = Field(30.0, gt=0, lt=180)
    slosh_gain_db: float = Field(6.0, gt=0)  # a slosh mode's, like a bending mode's
    slosh_phase_deg: float = Field(30.0, gt=0, lt=180)


STATIONS = ("gimbal_station", "attitude_sensor", "rate_gyro")  # the block's stations (m)


class ControlSpec(Strict):
    """The attitude loop (spec section 12): stations in m from the nose."""

    gimbal_station: float | None = Field(None, ge=0)  # None: the tail
    actuator: ActuatorSpec = ActuatorSpec()
    attitude_sensor: float | None = Field(None, ge=0)  # None: a quarter of the length
    rate_gyro: float | None = Field(None, ge=0)
    rate_gyro_dynamics: GyroSpec | None = None  # None: an ideal rate gyro
    delay: float = Field(0.0, ge=0)  # s, by a second-order Pade approximant
    gains: Literal["scheduled"] | GainsSpec = "scheduled"
    design: DesignSpec = DesignSpec()
    gain_scale: float = Field(1.0, gt=0)
    filters: list[FilterSpec] = Field(default_factory=list)
    integral: float = Field(0.0, ge=0)  # 1/s: K_I of the law's (s + K_I) / s; 0: none
    engine: EngineSpec = EngineSpec()
    requirements: RequirementsSpec = RequirementsSpec()

    @model_validator(mode="after")
    def _first_order_actuator(self) -> "ControlSpec":
        if self.actuator.order == 1 and (self.engine.mass > 0 or self.engine.inertia > 0):
            raise ValueError("actuator.order: a first-order actuator gives no gimbal "
                             "acceleration for the nozzle's inertia; use order 2 or "
                             "engine mass and inertia 0")
        return self
