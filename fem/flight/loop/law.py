"""The control law's numbers at a batch of flight states (:class:`Law`): the stations,
gains or their schedule's design, the integrator, the filters, the delay and the
actuator, each read from the control block's ``control/...`` paths (a campaign's value
or the file's; :func:`block_law`), and the integrator, filters and delay as the
sections of one chain (:func:`sections_of`).
"""

from dataclasses import dataclass

import numpy as np

from fem.flight.definition.control_paths import FILTER_NUMBERS
from lvstab.errors import InputError


# -- the block at flight states ------------------------------------------------------------
@dataclass(frozen=True)
class Law:
    """The numbers of the loop at each of a batch of flight states (each `batch`,
    float64 arrays; ``filters``: per filter ``(type, {name: batch})``)."""

    gimbal: np.ndarray
    attitude_sensor: np.ndarray
    rate_gyro: np.ndarray
    delay: np.ndarray
    gain_scale: np.ndarray
    omega_a: np.ndarray
    zeta_a: np.ndarray
    omega_c: np.ndarray
    zeta_c: np.ndarray
    omega_c_factor: np.ndarray
    omega_c_minimum: np.ndarray
    engine_mass: np.ndarray
    engine_arm: np.ndarray
    engine_inertia: np.ndarray
    filters: tuple
    gains: np.ndarray | None  # batch x 2 (K_p, K_d) given, or None: scheduled
    integral: np.ndarray | None = None  # K_I (1/s) of (s + K_I) / s; None: no integrator
    actuator_order: int = 2
    gyro: tuple | None = None  # (omega_g, zeta_g), each batch; None: an ideal rate gyro


def block_law(c, get, mach: np.ndarray, stations: tuple[np.ndarray, ...] | None = None
              ) -> Law:
    """The :class:`Law` of the control block ``c`` (a segment vehicle's or a data
    book's) at a batch of states: ``get(path)`` gives each ``control/...`` number
    (`batch`, a campaign's value or the file's), ``mach`` (`batch`) reads gain tables,
    ``stations`` (gimbal, attitude sensor, rate gyro; `batch` each, m) where the plant
    has stations on a mesh (NaN otherwise)."""
    nan = np.full(np.shape(mach), np.nan)
    gains = None
    g = c.gains
    if g != "scheduled":
        if g.mach is None:
            gains = np.stack([get("gains/K_p"), get("gains/K_d")], axis=1)
        else:
            gains = np.stack([np.interp(mach, g.mach, g.K_p), np.interp(mach, g.mach, g.K_d)],
                             axis=1)
    filters = tuple((f.type, {name: get(f"filters/{i}/{name}") for name in FILTER_NUMBERS
                              if getattr(f, name) is not None})
                    for i, f in enumerate(c.filters))
    engine = [get(f"engine/{name}") for name in ("mass", "arm", "inertia")]
    if c.actuator.order == 1 and (np.any(engine[0] > 0) or np.any(engine[2] > 0)):
        raise InputError("control/engine/mass: a first-order actuator gives no gimbal "
                         "acceleration for the nozzle's inertia; engine mass and inertia "
                         "must stay 0")
    integral = get("integral")
    dynamics = None
    if c.rate_gyro_dynamics is not None:
        dynamics = (get("rate_gyro_dynamics/omega"), get("rate_gyro_dynamics/zeta"))
    gimbal, sensor, gyro = stations if stations is not None else (nan, nan, nan)
    return Law(gimbal, sensor, gyro, get("delay"), get("gain_scale"), get("actuator/omega"),
               get("actuator/zeta"), get("design/omega_c"), get("design/zeta_c"),
               get("design/factor"), get("design/minimum"), *engine, filters, gains,
               integral if np.any(integral > 0) else None, c.actuator.order, dynamics)


def sections_of(law: Law) -> list:
    """The integrator, the filter chain and the delay as sections ``(b2, b1, b0, a1,
    a0)`` of ``(b2 s^2 + b1 s + b0) / (s^2 + a1 s + a0)`` or ``(b1, b0, a0)`` of ``(b1 s +
    b0) / (s + a0)`` (each `batch`)."""
    out = []
    zero, one = np.zeros_like(law.delay), np.ones_like(law.delay)
    if law.integral is not None:
        # (s + K_I) / s; a state of the batch with K_I = 0 gets the identity (s + 1e3) /
        # (s + 1e3) (a pole at the origin cancelled by a zero would stay a closed-loop pole)
        has = law.integral > 0
        out.append((one, np.where(has, law.integral, 1e3), np.where(has, 0.0, 1e3)))
    for kind, v in law.filters:
        if kind == "lag":
            out.append((zero, 1 / v["tau"], 1 / v["tau"]))
            continue
        if kind == "lead":  # (s / w_z + 1) / (s / w_p + 1) = (w_p / w_z s + w_p) / (s + w_p)
            w_z, w_p = v["omega_zero"], v["omega_pole"]
            out.append((w_p / w_z, w_p, w_p))
            continue
        w = v["omega"]
        if kind == "lowpass":
            out.append((zero, zero, w * w, 2 * v["zeta"] * w, w * w))
        else:
            out.append((one, 2 * v["zeta_zero"] * w, w * w, 2 * v["zeta_pole"] * w, w * w))
    tau = law.delay
    if np.any(tau > 0):
        # second-order Pade: (1 - s tau/2 + (s tau)^2/12) / (1 + s tau/2 + (s tau)^2/12),
        # divided through by tau^2/12; a state of the batch without a delay gets the
        # identity (s + 1e3)^2 / (s + 1e3)^2: its two extra poles far out on the left
        has = tau > 0
        safe = np.where(has, tau, 1.0)
        c1, c0 = 6 / safe, 12 / safe**2
        out.append((one, np.where(has, -c1, 2e3), np.where(has, c0, 1e6),
                    np.where(has, c1, 2e3), np.where(has, c0, 1e6)))
    return out
