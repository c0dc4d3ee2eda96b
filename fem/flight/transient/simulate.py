"""The response of the vehicle in time: its linear time-varying loop integrated along
the trajectory (``lvstab simulate``, docs/simulate.md).

The state ``X = [q, q', z]`` (the structure's coordinates, their rates, the control
block's states) follows ``X' = A(t) X + b(t)`` with ``A(t)`` the flight's own matrices
at the Mach number reached at time ``t`` (:mod:`fem.flight.transient.schedule`) and
``b(t)`` the inputs: an attitude command step, a lateral wind (a 1-cosine gust of
given length along the path flown, and a wind speed profile by altitude), integrated
by the fourth-order Runge-Kutta rule (:mod:`fem.flight.transient.integrator`). It
starts from rest or from an initial attitude error, rate or modal displacement.

Shapes: `B` samples, `T` times.
"""

from dataclasses import dataclass, field

import numpy as np
import torch

from fem.flight.ascent.parameters import Parameters
from fem.flight.definition.vehicle import Vehicle
from fem.flight.transient.integrator import coarsest_step, integrate
from fem.flight.transient.schedule import Schedule, schedule
from fem.matrices import DTYPE
from lvstab.errors import InputError


@dataclass(frozen=True)
class Gust:
    """A 1-cosine gust: the lateral wind ``speed / 2 (1 - cos(2 pi s / length))`` (m/s,
    along ``+w``) over the first ``length`` metres ``s`` of the path flown after
    ``start`` (s from lift-off)."""

    speed: float
    length: float
    start: float

    def __call__(self, s: np.ndarray) -> np.ndarray:
        inside = (s >= 0) & (s <= self.length)
        return np.where(inside, 0.5 * self.speed * (1 - np.cos(2 * np.pi * s / self.length)),
                        0.0)


@dataclass(frozen=True)
class Inputs:
    """What excites the vehicle: an initial rigid ``attitude`` error (rad) and pitch
    ``rate`` (rad/s), an initial displacement of elastic mode ``mode`` (its coordinate
    ``mode_amplitude``: the reduced route's stationary modes, 1 the first bending), an
    attitude ``command`` step (rad) at ``command_time`` (s; None: the window's start), a
    ``gust`` and a ``wind`` profile (altitudes m, speeds m/s; linear between, constant
    beyond)."""

    attitude: float = 0.0
    rate: float = 0.0
    mode: int = 1
    mode_amplitude: float = 0.0
    command: float = 0.0
    command_time: float | None = None
    gust: Gust | None = None
    wind: tuple[np.ndarray, np.ndarray] | None = None


@dataclass
class Response:
    """The outputs (name -> `B x T`) at the times ``t`` (`T`), each sample's Mach number
    there (`B x T`), the structural ``modes`` (`B x T x n`: their coordinates), the
    schedule's ``kinds`` and whether the loop was closed."""

    t: np.ndarray
    mach: np.ndarray
    outputs: dict
    modes: np.ndarray
    closed: bool
    kinds: tuple = ()
    extras: dict = field(default_factory=dict)

    def peaks(self) -> dict:
        """Each output's largest magnitude over the window (`B` each)."""
        return {k: np.abs(v).max(axis=1) for k, v in self.outputs.items()}


def simulate(vehicle: Vehicle, params: Parameters | None = None, *, start: float = 0.0,
             end: float | None = None, dt: float | None = None, node_step: float = 0.02,
             inputs: Inputs = Inputs(), method: str = "reduced", k: int = 6,
             loop: bool | None = None, stations: tuple = (), frozen: bool = False,
             states: bool = False, each=None) -> Response:
    """The response from ``start`` to ``end`` (s; default the earliest burnout) in steps
    ``dt`` (default: a third of the coarsest the fastest mode allows, 12 steps per its
    period: the rule's numerical damping of that mode below 3e-4), the matrices at nodes
    ``node_step`` apart; ``frozen``: every step at the window start's flight state (a
    time-invariant system, the frozen-time analysis' own); ``states``: keep the whole
    state (``extras["states"]``, `B x T x N`) with the first node's matrix and rows of
    sample 0 (``extras["A"]``, ``extras["rows"]``); ``each(k, steps)`` after each step
    (progress)."""
    params = Parameters() if params is None else params
    if end is None:
        from fem.flight.ascent.states import trajectories

        end = float(np.min(trajectories(vehicle, params.resolved(
            vehicle.chamber_pressure)).burnout_time))
    s = schedule(vehicle, params, start, end, node_step=node_step, method=method, k=k,
                 loop=loop, stations=stations)
    if frozen:
        s = _held(s)
    if s.method == "full" and dt is None:  # the step that reads the first k modes
        reduced = schedule(vehicle, params, start, min(end, start + 2 * node_step), k=k,
                           node_step=node_step, loop=loop)
        dt = float(_times(reduced, start, end, None)[1] - start)
    return fly(s, inputs, dt, each=each, states=states)


def fly(s: Schedule, inputs: Inputs = Inputs(), dt: float | None = None, *, each=None,
        states: bool = False) -> Response:
    """The response on the schedule ``s`` over its nodes' window (:func:`simulate`'s
    steps, inputs and ``states``), for a caller that reads the schedule too."""
    start, end = float(s.nodes[0]), float(s.nodes[-1])
    t = _times(s, start, end, dt, check=s.method != "full")
    r = _integrate(s, t, inputs, each, states)
    if states:
        r.extras["A"] = s.A[0, 0]
        r.extras["rows"] = {k: v[0, 0].numpy() for k, v in s.rows.items()}
    return r


def _held(s: Schedule) -> Schedule:
    """The schedule with every node's matrices, rows and columns the first node's."""
    from dataclasses import replace

    def hold(v):
        return None if v is None else v[:1].expand_as(v).clone()

    return replace(s, A=hold(s.A), columns={k: hold(v) for k, v in s.columns.items()},
                   rows={k: hold(v) for k, v in s.rows.items()}, phi=hold(s.phi))


def _times(s: Schedule, start: float, end: float, dt: float | None,
           check: bool = True) -> np.ndarray:
    """Uniform times from ``start`` to ``end``; ``dt`` checked against the fastest mode
    kept (at the first, middle and last node: the fastest mode moves slowly; not on the
    full route, whose exponential rule is stable at any step)."""
    coarsest = np.inf
    if check or dt is None:
        picks = sorted({0, s.nodes.size // 2, s.nodes.size - 1})
        coarsest = coarsest_step(s.A[picks].reshape(-1, s.size, s.size))
    if dt is None:
        dt = coarsest / 3
    elif check and dt > coarsest:
        raise InputError(f"--dt: {dt:g} s is too coarse for the fastest mode kept (expected "
                         f"at most {coarsest:.3g} s: four steps per period)")
    if not dt > 0:
        raise InputError(f"--dt: expected a step > 0 s, got {dt:g}")
    steps = max(1, int(np.ceil((end - start) / dt - 1e-9)))
    return np.linspace(start, end, steps + 1)


def _integrate(s: Schedule, t: np.ndarray, inputs: Inputs, each, keep: bool = False
               ) -> Response:
    B, n = s.mach.shape[0], s.n
    x = _initial(s, inputs)
    wind = wind_speed(s, inputs)
    # the wind at every time a step reads it (its ends and midpoints), once: B x (2T - 1)
    speeds = None if wind is None else wind(np.linspace(t[0], t[-1], 2 * t.size - 1))
    forcing = _forcing(s, inputs, t, speeds)
    names = list(s.rows)
    rows = torch.stack([s.rows[k] for k in names], dim=2) if names else None  # J x B x R x N
    read_out = torch.zeros(t.size, B, len(names), dtype=DTYPE)

    def read(i: int, x: torch.Tensor) -> None:  # each step's outputs while it is at hand
        if rows is not None:
            read_out[i] = (s.interpolate(rows, float(t[i])) @ x[..., None])[..., 0]

    def after(k: int, x: torch.Tensor) -> None:
        read(k + 1, x)
        if each is not None:
            each(k, t.size - 1)

    read(0, x)
    states = integrate(x, t, s.matrix, forcing, after,
                       rule="exponential" if s.method == "full" else "rk4")
    mach = s.at_nodes(s.mach, t)
    outputs = {k: read_out[:, :, j].T.numpy().copy() for j, k in enumerate(names)}
    w = np.zeros_like(mach) if speeds is None else speeds[:, ::2]
    if speeds is not None:
        outputs["wind"] = w
    if "lateral_velocity" in outputs:  # the flow's angle at the centre of mass
        outputs["angle_of_attack"] = outputs["attitude"] - (
            outputs["lateral_velocity"] - w) / s.at_nodes(s.speed, t)
    r = Response(t, mach, outputs, states[:, :, :n].transpose(0, 1).numpy().copy(), s.closed,
                 s.kinds)
    if keep:
        r.extras["states"] = states.transpose(0, 1).numpy().copy()
    return r


def _initial(s: Schedule, inputs: Inputs) -> torch.Tensor:
    """The state at the window's start: the rigid pitch ``phi`` times the attitude and
    rate errors (closed loop), the elastic mode's coordinate."""
    B, N, n = s.mach.shape[0], s.size, s.n
    x = torch.zeros(B, N, dtype=DTYPE)
    if inputs.attitude or inputs.rate:
        if s.phi is None:
            raise InputError("--attitude/--rate: an open-loop vehicle has no attitude "
                             "reference; give --mode I=A (an elastic mode's displacement) instead")
        x[:, :n] += inputs.attitude * s.phi[0]
        x[:, n : 2 * n] += inputs.rate * s.phi[0]
    if inputs.mode_amplitude:
        index = 1 + inputs.mode  # after the two rigid modes
        if not 1 <= inputs.mode <= n - 2:
            raise InputError(f"--mode: expected an elastic mode 1..{n - 2}, got {inputs.mode}")
        x[:, index] += inputs.mode_amplitude
    return x


def _forcing(s: Schedule, inputs: Inputs, t: np.ndarray, speeds: np.ndarray | None):
    """``b(time)`` (`B x N`, or None without an input) at the steps' ends and midpoints
    of ``t``: the command step's column times its size after its time, the wind's
    column times ``speeds`` (`B x (2T - 1)`: :func:`wind_speed` at those times, the
    gust's and the profile's speed at the sample's path and altitude)."""
    B = s.mach.shape[0]
    start = float(t[0]) if inputs.command_time is None else inputs.command_time
    gust = inputs.gust
    if inputs.command and "command" not in s.columns:
        raise InputError("--command: an open-loop vehicle takes no attitude command")
    if gust is not None:
        entered = s.at_nodes(s.distance, np.array([gust.start]))[:, 0]
        if gust.start < t[0] or gust.start > t[-1]:
            raise InputError(f"--gust: starts at {gust.start:g} s, outside the window "
                             f"{t[0]:g}..{t[-1]:g} s")
        flown = s.distance[:, -1] - entered
        if np.any(flown < gust.length):
            raise InputError(f"--gust: {gust.length:g} m is longer than the flight after "
                             f"{gust.start:g} s ({float(flown.min()):.0f} m to the "
                             "window's end)")
    if not inputs.command and speeds is None:
        return lambda time: None
    half = 0.5 * float(t[1] - t[0])  # t: at least one step

    def b(time: float) -> torch.Tensor:
        out = torch.zeros(B, s.size, dtype=DTYPE)
        if inputs.command and time >= start:
            out += inputs.command * s.interpolate(s.columns["command"], time)
        if speeds is not None:
            speed = speeds[:, round((time - float(t[0])) / half)]
            out += torch.as_tensor(speed, dtype=DTYPE)[:, None] * s.interpolate(
                s.columns["gust"], time)
        return out

    return b


def wind_speed(s: Schedule, inputs: Inputs):
    """The lateral wind each sample meets, ``speed(times)`` (`B x T`, m/s along ``+w``):
    the gust's along the path flown since it was entered, the profile's at the
    altitude reached; None without either."""
    gust = inputs.gust
    if gust is None and inputs.wind is None:
        return None
    entered = (None if gust is None else
               s.at_nodes(s.distance, np.array([gust.start]))[:, 0])

    def speed(times: np.ndarray) -> np.ndarray:
        out = np.zeros((s.mach.shape[0], times.size))
        if gust is not None:
            path = s.at_nodes(s.distance, times) - entered[:, None]
            out += gust(path) * (times >= gust.start)[None]
        if inputs.wind is not None:
            out += np.interp(s.at_nodes(s.altitude, times), *inputs.wind)
        return out

    return speed
