"""Trajectories from rest (eq 59) of many samples at once.

``cdot = (f_t - f_s - p_x l) / M(t)`` (minus ``g`` in vertical ascent when gravity is
on), ``h' = c``, burned mass ``m_b' = mdot``. All samples are integrated together by
``solve_ivp`` with the speed ``c`` as the independent variable (``dt/dc = 1 / cdot``,
``dh/dc = c / cdot``, ``dm_b/dc = mdot / cdot``): ``c`` rises monotonically while the
motor burns, so every sample shares one grid of speeds, and a sweep in sea-level
Mach number needs no inversion. The integration stops at a terminal event, the
burnout of the last sample; each sample's own burnout is located on the dense
output. (Past its own burnout a sample's equations run on as if still burning; no
state past burnout is ever returned.) With ``max_mach`` the integration may stop
before late samples burn out; their ``burnout_mach`` is then the integration's end,
beyond ``max_mach``.

The adaptive step sequence depends on every sample integrated together, so a sample
integrated in another batch differs at the integrator's tolerance (``rtol = 1e-10``);
the same batch always gives the same numbers.
"""

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from fem.flight.ascent.pressure_profile import (  # noqa: F401 (the names' old home)
    PressureProfile,
    TabulatedProfile,
    constant_pressure,
    tabulated_profile,
)
from fem.flight.ascent.variants import Fleet
from fem.flight.definition.aerodynamics import nose_axial_coefficient, skin_friction_coefficient
from fem.flight.definition.atmosphere import SEA_LEVEL_SPEED_OF_SOUND, air
from fem.flight.definition.propulsion import NozzleBatch
from fem.flight.definition.vehicle import Vehicle
from lvstab.errors import InputError, NumericalError

G0 = 9.80665
BURNOUT_TOLERANCE = 1e-8
"""Relative shortfall of the burned mass below the propellant that still counts as
burnt out: the integration's ``rtol = 1e-10`` accumulated over its steps, with margin;
Newton then places the burnout on the dense output."""

LIFTOFF_MESSAGE = ("motor: thrust at lift-off does not exceed the weight and drag; raise "
                   "chamber_pressure or target_thrust")


def liftoff_acceleration(vehicle: Vehicle, chamber_pressure: np.ndarray,
                         profile: PressureProfile = constant_pressure,
                         fleet: Fleet | None = None) -> np.ndarray:
    """``cdot`` at rest on the pad (m/s², `n`): thrust over mass, less ``g`` with gravity
    on (drag and friction vanish at rest). A trajectory needs it positive. ``fleet``:
    the samples' own vehicles (`n`), if they differ.
    """
    fleet = fleet or Fleet.of(vehicle)
    p_c = np.asarray(chamber_pressure, dtype=float) * profile(np.zeros(1))
    thrust = fleet.nozzle.performance(p_c, float(air(0.0).pressure)).thrust
    return thrust / fleet.rows("mass") - (G0 if vehicle.spec.flight.gravity else 0.0)


def _per(value, index):
    """A per-sample array at ``index``, or a shared number as it is."""
    return value if np.ndim(value) == 0 else np.asarray(value)[index]


@dataclass(frozen=True)
class State:
    """Flight states: every field `n_samples x n_mach`."""

    mach: np.ndarray
    time: np.ndarray
    speed: np.ndarray
    acceleration: np.ndarray  # cdot, m/s²
    sensed_acceleration: np.ndarray  # cdot + g cos(theta_g) with gravity, else cdot
    altitude: np.ndarray
    dynamic_pressure: np.ndarray
    mass: np.ndarray
    burned: np.ndarray
    chamber_pressure: np.ndarray
    thrust: np.ndarray
    mass_flow: np.ndarray
    nose_drag: np.ndarray  # f_s, N
    friction_per_length: np.ndarray  # p_x, N/m
    theta_g: np.ndarray | None = None  # gravity's angle to the axis (rad); 0 vertical
    fleet: Fleet | None = None  # the rows' own vehicles (set by Trajectories.at_mach)

    def field(self, name: str, element: bool = False):
        """The rows' vehicle field ``name`` shaped to broadcast with the state's
        `n_rows x n_mach` (element fields: `n_rows x 1 x n_elem`), or shared as it is."""
        value = self.fleet.values[name]
        if name not in self.fleet.varied:
            return value
        return value[:, None, :] if element else value[:, None]


class _Pieces:
    """Dense outputs of consecutive ``solve_ivp`` spans as one: ``sol(c)``."""

    def __init__(self, pieces: list) -> None:
        self.pieces = pieces
        self.sol = self._evaluate

    def _evaluate(self, c: np.ndarray) -> np.ndarray:
        c = np.asarray(c, dtype=float)
        out = self.pieces[0].sol(np.clip(c, self.pieces[0].t[0], self.pieces[0].t[-1]))
        for piece in self.pieces[1:]:
            inside = c >= piece.t[0]
            if np.any(inside):
                out[:, inside] = piece.sol(np.clip(c[inside], piece.t[0], piece.t[-1]))
        return out


class Trajectories:
    """Flights of one vehicle for many samples of the aerodynamic and motor scales.

    ``nose_drag_scale``, ``friction_scale``, ``chamber_pressure`` (Pa): `n_samples`;
    ``fleet``: the samples' own vehicles where they differ (mass, propellant, nozzle,
    cone angle, areas), else ``vehicle``.
    """

    def __init__(self, vehicle: Vehicle, *, nose_drag_scale=1.0, friction_scale=1.0,
                 chamber_pressure=None, profile: PressureProfile = constant_pressure,
                 max_mach: float | None = None, fleet: Fleet | None = None):
        p_c = vehicle.chamber_pressure if chamber_pressure is None else chamber_pressure
        arrays = np.broadcast_arrays(*(np.atleast_1d(np.asarray(a, dtype=float))
                                       for a in (nose_drag_scale, friction_scale, p_c)))
        self.nose_drag_scale, self.friction_scale, self.chamber_pressure = arrays
        self.vehicle, self.profile, self.max_mach = vehicle, profile, max_mach
        self.n = self.chamber_pressure.size
        self.fleet = fleet or Fleet.of(vehicle, self.n)
        self._solve(max_mach)

    def forces(self, c: np.ndarray, h: np.ndarray, burned: np.ndarray,
               rows: np.ndarray | None = None, theta_g: np.ndarray | float = 0.0,
               t: np.ndarray | float = 0.0) -> dict[str, np.ndarray]:
        """Thrust, flow, drag and accelerations of the samples ``rows`` (default: all):
        arguments and results `n_rows [x m]`; ``theta_g``: gravity's angle to the
        vehicle axis (the flight-path angle from the vertical; 0 in vertical ascent);
        ``t`` the time (s), for the tanks that drain at their own flow.
        """
        v, fleet = self.vehicle, self.fleet
        rows = slice(None) if rows is None else np.asarray(rows)
        col = (rows,) + (None,) * (np.ndim(c) - 1)
        atm = air(h)
        mach = self.mach_of(c, atm.speed_of_sound)
        p_c = self.chamber_pressure[col] * self.profile(mach)
        if isinstance(fleet.nozzle, NozzleBatch):
            perf = fleet.nozzle.performance(p_c, atm.pressure, col)
        else:
            perf = fleet.nozzle.performance(p_c, atm.pressure)
        q = 0.5 * atm.density * c**2
        angle = _per(fleet.rows("cone_half_angle_deg"), col)
        f_s = self.nose_drag_scale[col] * nose_axial_coefficient(mach, angle) \
            * q * _per(fleet.rows("reference_area"), col)
        reynolds = atm.density * c * v.mesh.length / atm.viscosity
        p_x = self.friction_scale[col] * skin_friction_coefficient(reynolds) * q \
            * _per(fleet.rows("wetted_area"), col) / v.mesh.length
        mass = _per(fleet.rows("mass"), col) - burned - self._drained(t, col)
        sensed = (perf.thrust - f_s - p_x * v.mesh.length) / mass
        gravity = G0 if v.spec.flight.gravity else 0.0
        return {"mach": mach, "p_c": p_c, "thrust": perf.thrust, "mdot": perf.mass_flow,
                "q": q, "f_s": f_s, "p_x": p_x, "mass": mass, "sensed": sensed,
                "cdot": sensed - gravity * np.cos(theta_g)}

    def _drained(self, t, col) -> np.ndarray | float:
        """The liquid the tanks on their own flows have lost by time ``t`` (kg): ``sum
        min(F t, m_L)`` (0 without such tanks; an emptied tank is refused at burnout)."""
        total = 0.0
        for tank in self.vehicle.tanks:
            key = f"tanks/{tank.name}"
            flow = self.fleet.rows(f"{key}/flow")
            if np.any(np.asarray(flow) > 0):
                total = total + np.minimum(_per(flow, col) * t,
                                           _per(self.fleet.rows(f"{key}/liquid"), col))
        return total

    def mach_of(self, c: np.ndarray, local_speed_of_sound: np.ndarray) -> np.ndarray:
        if self.vehicle.spec.flight.mach_reference == "local":
            return c / local_speed_of_sound
        return c / SEA_LEVEL_SPEED_OF_SOUND

    def _solve(self, max_mach: float | None) -> None:
        v, n = self.vehicle, self.n
        propellant = self.fleet.rows("propellant_mass")
        if not np.all(liftoff_acceleration(v, self.chamber_pressure, self.profile,
                                           self.fleet) > 0):
            raise InputError(LIFTOFF_MESSAGE)

        def rhs(c: float, y: np.ndarray) -> np.ndarray:
            t, h, burned = y.reshape(3, n)
            f = self.forces(np.full(n, c), h, burned, t=t)
            cdot = f["cdot"]
            if np.any(cdot <= 0):
                raise NumericalError("trajectory: the vehicle stops accelerating before "
                                     "burnout; a Mach sweep needs a monotonic speed")
            return np.concatenate([1 / cdot, c / cdot, f["mdot"] / cdot])

        def last_burnout(c: float, y: np.ndarray) -> float:
            return float(np.min(y[2 * n :] - propellant))
        last_burnout.terminal = True
        last_burnout.direction = 1

        # enough speed for any burnout: the ideal rocket's delta-v with the largest V_e
        ve = float(np.max(self.fleet.nozzle.performance(self.chamber_pressure * 2).exit_velocity))
        mass = self.fleet.rows("mass")
        c_end = 1.5 * ve * float(np.max(np.log(mass / (mass - propellant)))) + 10.0
        if max_mach is not None:
            c_end = min(c_end, max_mach * SEA_LEVEL_SPEED_OF_SOUND * 1.5 + 10.0)
        if v.spec.flight.trajectory == "gravity_turn":
            self._solve_turn(c_end, propellant)
        else:
            sol = solve_ivp(rhs, (0.0, c_end), np.zeros(3 * n), events=last_burnout,
                            dense_output=True, rtol=1e-10, atol=1e-8)
            if sol.status < 0:
                raise NumericalError(f"trajectory: integration failed ({sol.message})")
            self._sol, self.c_end = sol, float(sol.t[-1])
            self._terminated = sol.status == 1
        self._locate_burnout()

    def _solve_turn(self, c_end: float, propellant) -> None:
        """A gravity turn: vertical to ``pitch_over_speed``, then the flight-path angle
        ``gamma`` (from the vertical) starts at ``pitch_over_deg`` and follows
        ``gamma' = g sin(gamma) / c`` with ``h' = c cos(gamma)`` and
        ``cdot = sensed - g cos(gamma)``; the angle of attack stays at its trim
        value, so gravity meets the axis at ``theta_g = gamma``. State
        ``(t, h, m_b, gamma)`` per sample, in the speed ``c``.
        """
        n, flight = self.n, self.vehicle.spec.flight
        c_kick = min(flight.pitch_over_speed, c_end)

        def rhs(c: float, y: np.ndarray, turning: bool) -> np.ndarray:
            t, h, burned, gamma = y.reshape(4, n)
            f = self.forces(np.full(n, c), h, burned, theta_g=gamma, t=t)
            cdot = f["cdot"]
            if np.any(cdot <= 0):
                raise NumericalError("trajectory: the vehicle stops accelerating before "
                                     "burnout; a Mach sweep needs a monotonic speed")
            turn = G0 * np.sin(gamma) / (c * cdot) if turning else np.zeros(n)
            return np.concatenate([1 / cdot, c * np.cos(gamma) / cdot, f["mdot"] / cdot, turn])

        def last_burnout(c: float, y: np.ndarray, turning: bool = False) -> float:
            return float(np.min(y[2 * n : 3 * n] - propellant))
        last_burnout.terminal = True
        last_burnout.direction = 1
        pieces = []
        y0 = np.zeros(4 * n)
        for turning, span in ((False, (0.0, c_kick)), (True, (c_kick, c_end))):
            if span[1] <= span[0]:
                break
            sol = solve_ivp(rhs, span, y0, events=last_burnout, dense_output=True,
                            rtol=1e-10, atol=1e-8, args=(turning,))
            if sol.status < 0:
                raise NumericalError(f"trajectory: integration failed ({sol.message})")
            pieces.append(sol)
            if sol.status == 1:  # the last sample burnt out before the pitch-over
                break
            y0 = sol.y[:, -1].copy()
            y0[3 * n :] = np.radians(flight.pitch_over_deg)
        self._sol = _Pieces(pieces)
        self.c_end = float(pieces[-1].t[-1])
        self._terminated = pieces[-1].status == 1

    def _state_at_speed(self, c: np.ndarray, rows: np.ndarray | None = None
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``t, h, m_b`` at speeds ``c`` (`n_rows x m`, each row its own speeds) of the
        samples ``rows`` (default: all).
        """
        return self._path_at_speed(c, rows)[:3]

    def _path_at_speed(self, c: np.ndarray, rows: np.ndarray | None = None
                       ) -> tuple[np.ndarray, ...]:
        """``t, h, m_b, theta_g`` at speeds ``c`` (as :meth:`_state_at_speed`)."""
        rows = np.arange(self.n) if rows is None else np.asarray(rows)
        flat = np.clip(c.reshape(-1), 0.0, self.c_end)
        values = self._sol.sol(flat)
        k = values.shape[0] // self.n
        out = values.reshape(k, self.n, flat.size)
        index = np.arange(flat.size).reshape(c.shape)
        sample = rows[:, None]
        gamma = out[3][sample, index] if k == 4 else np.zeros(c.shape)
        return out[0][sample, index], out[1][sample, index], out[2][sample, index], gamma

    def _locate_burnout(self) -> None:
        """Each sample's burnout speed, time and Mach number.

        The burn has ended for a sample at the first grid point where its burned mass is
        within the integrator's tolerance of its propellant (``BURNOUT_TOLERANCE``
        relative), and for every sample where the terminal event ended the integration
        (the last burnout is the event's root: the dense output there can fall a few
        units of round-off short, and which way it falls depends on the CPU's
        floating-point paths). Newton on the dense output then places each burnout.
        """
        grid = np.linspace(0.0, self.c_end, 4001)
        propellant = np.broadcast_to(np.asarray(self.fleet.rows("propellant_mass"), float),
                                     (self.n,))
        burned = self._sol.sol(grid)[2 * self.n : 3 * self.n]  # n x grid
        reached = burned >= propellant[:, None] * (1 - BURNOUT_TOLERANCE)
        if self._terminated:
            reached[:, -1] = True
        if not np.all(reached[:, -1]) and self.max_mach is None:
            raise NumericalError("trajectory: a sample did not burn out within the "
                                 f"integration range (speed {self.c_end:.0f} m/s)")
        first = np.where(reached[:, -1], np.argmax(reached, axis=1), grid.size - 1)
        c = grid[first].astype(float)
        for _ in range(6):  # Newton on m_b(c) = m_prop, dm_b/dc = mdot / cdot
            t, h, m_b, gamma = self._path_at_speed(c[:, None])
            f = self.forces(c[:, None], h, m_b, theta_g=gamma, t=t)
            c = np.clip(c - (m_b[:, 0] - propellant)
                        / (f["mdot"][:, 0] / f["cdot"][:, 0]), 0.0, self.c_end)
        c = np.where(reached[:, -1], c, self.c_end)  # beyond the range asked for: its end
        t, h, _ = self._state_at_speed(c[:, None])
        self.burnout_speed = c
        self.burnout_time = t[:, 0]
        self.burnout_mach = self.mach_of(c, air(h[:, 0]).speed_of_sound)
        for tank in self.vehicle.tanks:  # a tank on its own flow must last to burnout
            key = f"tanks/{tank.name}"
            flow = np.broadcast_to(self.fleet.rows(f"{key}/flow"), (self.n,))
            empty = np.broadcast_to(self.fleet.rows(f"{key}/liquid"), (self.n,)) / np.where(
                flow > 0, flow, 1.0)
            short = (flow > 0) & (empty <= self.burnout_time)
            if np.any(short):
                i = int(np.argmax(short))
                raise InputError(f"{key}/flow: the tank empties at t = {empty[i]:.3f} s, "
                                 f"before burnout (t = {self.burnout_time[i]:.3f} s); a "
                                 "smaller flow or more liquid")

    def along(self, c: np.ndarray) -> dict[str, np.ndarray]:
        """Every sample's ``time``, ``altitude`` and ``mach`` (`n x G` each) at the shared
        speeds ``c`` (`G`, m/s, within the integration's range): one evaluation of the
        dense output for all samples (:meth:`at_mach` evaluates it at each row's own
        speeds: `n` times the work for a grid every row shares). Past a sample's
        burnout the values are the integration's, not a flight's."""
        c = np.asarray(c, dtype=float)
        values = self._sol.sol(np.clip(c, 0.0, self.c_end))
        out = values.reshape(values.shape[0] // self.n, self.n, c.size)
        t, h = out[0], out[1]
        mach = np.broadcast_to(self.mach_of(c[None], air(h).speed_of_sound), t.shape)
        return {"time": t, "altitude": h, "mach": mach}

    def take(self, rows: np.ndarray) -> "TrajectoryRows":
        """The samples ``rows`` (`k` positions) of these flights, read from this batch's
        integration (the same numbers, none integrated again)."""
        return TrajectoryRows(self, np.asarray(rows, dtype=int))

    def at_mach(self, mach: np.ndarray, rows: np.ndarray | None = None) -> State:
        """States at Mach numbers ``mach`` (`n_mach`, or `n_rows x n_mach`) of the samples
        ``rows`` (default: all).
        """
        rows = np.arange(self.n) if rows is None else np.asarray(rows)
        mach = np.asarray(mach, dtype=float)
        mach = np.broadcast_to(mach if mach.ndim == 2 else mach[None], (rows.size, mach.shape[-1]))
        if np.any(mach < 0) or np.any(mach > self.burnout_mach[rows, None] + 1e-9):
            raise InputError(f"mach: expected 0..burnout (Mach {self.burnout_mach[rows].min():.4f}"
                             f" for the earliest sample), got {mach.min():g}..{mach.max():g}")
        c = mach * SEA_LEVEL_SPEED_OF_SOUND
        if self.vehicle.spec.flight.mach_reference == "local":  # invert M = c / a(h(c))
            for _ in range(20):
                _, h, _ = self._state_at_speed(c, rows)
                c = mach * air(h).speed_of_sound
        t, h, m_b, gamma = self._path_at_speed(c, rows)
        f = self.forces(c, h, m_b, rows, theta_g=gamma, t=t)
        return State(mach=f["mach"], time=t, speed=c, acceleration=f["cdot"],
                     sensed_acceleration=f["sensed"], altitude=h, dynamic_pressure=f["q"],
                     mass=f["mass"], burned=m_b, chamber_pressure=f["p_c"], thrust=f["thrust"],
                     mass_flow=f["mdot"], nose_drag=f["f_s"], friction_per_length=f["p_x"],
                     theta_g=gamma, fleet=self.fleet.take(rows))


class TrajectoryRows:
    """Some samples of a batch's flights (:meth:`Trajectories.take`): their states,
    burnouts and chamber pressures, read from the batch's own integration."""

    def __init__(self, batch: Trajectories, rows: np.ndarray):
        self.batch, self.rows, self.n = batch, rows, rows.size
        self.vehicle, self.fleet = batch.vehicle, batch.fleet.take(rows)
        self.chamber_pressure = batch.chamber_pressure[rows]
        self.burnout_mach, self.burnout_time = batch.burnout_mach[rows], batch.burnout_time[rows]

    def at_mach(self, mach: np.ndarray, rows: np.ndarray | None = None) -> State:
        """:meth:`Trajectories.at_mach` of these samples ``rows`` (default: all)."""
        return self.batch.at_mach(mach, self.rows if rows is None else self.rows[rows])
