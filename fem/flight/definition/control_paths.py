"""The control block's numbers as vehicle paths (``control/...``), for ``--set`` and
campaigns: every number by its path with the file's defaults resolved
(:func:`control_numbers`), the file's own value at a path (:func:`spec_value`), and a
value written back into a vehicle file's data (:func:`write_value`).
"""

import numpy as np

from fem.flight.definition.spec import VehicleSpec

SENSOR_DEFAULT = 0.25  # share of the length: the spec's forward instrument bay
FILTER_NUMBERS = ("omega", "zeta", "zeta_zero", "zeta_pole", "tau", "omega_zero", "omega_pole")


def control_numbers(spec: VehicleSpec) -> dict[str, float]:
    """Every number of the vehicle's control block by its path (``control/...``), the
    defaults the file leaves out resolved (the gimbal at the tail, the sensors at a
    quarter of the length; ``design/omega_c`` NaN: the default rule). Empty without a
    control block."""
    c = spec.control
    if c is None:
        return {}
    length = spec.length
    gimbal = length if c.gimbal_station is None else c.gimbal_station
    out = block_numbers(c, {
        "gimbal_station": gimbal,
        "attitude_sensor": (SENSOR_DEFAULT * length if c.attitude_sensor is None
                            else c.attitude_sensor),
        "rate_gyro": SENSOR_DEFAULT * length if c.rate_gyro is None else c.rate_gyro})
    if c.engine.point_mass is not None:  # the nozzle is that point mass
        nozzle = next(m for m in spec.masses if m.name == c.engine.point_mass)
        out.update({"control/engine/mass": nozzle.mass,
                    "control/engine/arm": nozzle.station - gimbal,
                    "control/engine/inertia": nozzle.inertia})
    return out


def block_numbers(c, stations: dict[str, float]) -> dict[str, float]:
    """The numbers of a control block ``c`` by path, with the ``stations`` given (a
    segment vehicle's in m; a data book names its stations, so none)."""
    out = {
        **stations,
        "delay": c.delay, "gain_scale": c.gain_scale, "integral": c.integral,
        "actuator/omega": c.actuator.omega, "actuator/zeta": c.actuator.zeta,
        "design/omega_c": np.nan if c.design.omega_c is None else c.design.omega_c,
        "design/zeta_c": c.design.zeta_c, "design/factor": c.design.factor,
        "design/minimum": c.design.minimum,
        "engine/mass": c.engine.mass, "engine/arm": c.engine.arm,
        "engine/inertia": c.engine.inertia,
    }
    if c.rate_gyro_dynamics is not None:
        out["rate_gyro_dynamics/omega"] = c.rate_gyro_dynamics.omega
        out["rate_gyro_dynamics/zeta"] = c.rate_gyro_dynamics.zeta
    if c.gains != "scheduled" and c.gains.mach is None:
        out["gains/K_p"], out["gains/K_d"] = float(c.gains.K_p), float(c.gains.K_d)
    for i, f in enumerate(c.filters):
        for name in FILTER_NUMBERS:
            if getattr(f, name) is not None:
                out[f"filters/{i}/{name}"] = getattr(f, name)
    return {f"control/{k}": float(v) for k, v in out.items()}


ENGINE_PATHS = ("control/engine/mass", "control/engine/arm", "control/engine/inertia")


def control_paths(spec: VehicleSpec) -> list[str]:
    """The control numbers a parameter may name (:func:`control_numbers`' paths; not the
    engine's where the nozzle is a point mass: its numbers are the mass's)."""
    engine = spec.control is not None and spec.control.engine.point_mass is not None
    return [p for p in control_numbers(spec) if not (engine and p in ENGINE_PATHS)]


def spec_value(spec: VehicleSpec, path: str) -> float | None:
    """The file's own value at a control path (``None``: left out, a default)."""
    node: object = spec.control
    for key in path.split("/")[1:]:
        node = node[int(key)] if isinstance(node, list) else getattr(node, key, None)
        if node is None:
            return None
    return float(node)


def write_value(data: dict, path: str, value: float) -> None:
    """Write ``value`` at a control path into a vehicle file's dumped data."""
    node = data["control"]
    keys = path.split("/")[1:]
    for key in keys[:-1]:
        node = node[int(key)] if isinstance(node, list) else node[key]
    node[keys[-1]] = value
