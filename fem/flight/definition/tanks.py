"""Liquid tanks on a segment vehicle: the liquid out of the beam's distributed mass and
into the equivalent mechanical model of :mod:`fem.flight.definition.slosh`, at every flight state.

A tank's liquid is part of its segment's mass (docs/vehicle-format.md "Tanks"). The
beam keeps the rest of the segment (:func:`liquid_per_length` comes off ``rhoA``; a
``drain: motor`` tank's segment burns no propellant of the beam's own, the burn
leaves through the tank). Axially the whole liquid rests on the tank's flat bottom:
the axial force jumps there by ``a m_L`` (the coefficient table's mass-ahead fields).
Laterally, at each flight state the liquid of depth ``h`` (``m_L / (rho pi R^2)``)
under the sensed acceleration ``a`` is the fixed mass ``m_0`` at ``x_b - h_0`` (in the
beam's mass matrix, read by the beam's shape functions there; carried on rigidly
past an end) and per slosh mode a mass ``m_n`` on the spring ``k_n = m_n omega_n^2``
and dashpot ``c_n = 2 zeta m_n omega_n`` (``zeta`` the baffles' damping) at ``x_b -
h_n``, whose absolute lateral displacement ``u_n`` is a new coordinate after the
structure's (:func:`augment`)::

    [M + m_0 r_0 r_0^T    0  ] [q'']   [C + c r r^T   -c r] [q' ]   [K + k r r^T   -k r] [q]
    [0                  m_n  ] [u''] + [-c r^T         c  ] [u' ] + [-k r^T         k  ] [u] = 0

(one row and column per mode; ``r`` the reader of ``w`` at the mass's station, in the
structure's coordinates: the mesh's dofs or a basis' modes). The spring acts between
the mass and the tank wall beside it, so a rigid motion of the vehicle strains none.
"""

from dataclasses import dataclass

import numpy as np
import torch

from fem.flight.definition.slosh import cylinder
from fem.matrices import DTYPE, Matrices

NUMBERS = ("radius", "density", "fill", "damping", "flow")  # vehicle paths tanks/<name>/...
EMPTY = 1e-6  # a tank whose liquid falls below this share of its lift-off liquid: empty


@dataclass(frozen=True)
class Tank:
    """A tank resolved on the vehicle's mesh: its segment's elements, the bottom's
    station (m from the nose), its length, how it drains (``share``: kg of its liquid
    per kg of propellant burned, 0 for ``drain: none``) and its modes."""

    name: str
    elements: np.ndarray
    segment_length: float
    bottom: float
    length: float
    share: float
    modes: int


def tanks_of(vehicle) -> tuple[Tank, ...]:
    """The vehicle's tanks (:class:`Tank`), in the file's order."""
    spec, mesh = vehicle.spec, vehicle.mesh
    names = [s.name for s in spec.segments]
    ends = np.concatenate([[0.0], np.cumsum([s.length for s in spec.segments])])
    out = []
    for t in spec.tanks:
        i = names.index(t.segment)
        seg = spec.segments[i]
        elements = np.flatnonzero(mesh.segment_of == i)
        share = seg.length / vehicle.burn_length if t.drain == "motor" else 0.0
        out.append(Tank(t.name, elements, seg.length,
                        float(ends[i + 1] if t.bottom is None else t.bottom),
                        float(seg.length if t.length is None else t.length), share, t.modes))
    return tuple(out)


def tank_values(spec) -> dict[str, float]:
    """Every tank's numbers by path (``tanks/<name>/<number>``) and its lift-off liquid
    (``tanks/<name>/liquid``, kg: derived, not a path). ``fill`` of a ``drain: motor``
    tank is its lift-off fill."""
    segments = {s.name: s for s in spec.segments}
    out = {}
    for t in spec.tanks:
        seg = segments[t.segment]
        length = seg.length if t.length is None else t.length
        full = t.density * np.pi * t.radius**2 * length
        if t.drain == "motor":
            liquid = seg.mass_per_length * seg.propellant_fraction * seg.length
            fill = liquid / full
        else:
            fill = t.fill
            liquid = full * fill
        for name, value in (("radius", t.radius), ("density", t.density), ("fill", fill),
                            ("damping", t.damping), ("liquid", liquid),
                            ("flow", t.flow or 0.0)):
            out[f"tanks/{t.name}/{name}"] = float(value)
    return out


def tank_paths(spec) -> list[str]:
    """The tank numbers a parameter may name (not a motor-drained tank's fill)."""
    return [f"tanks/{t.name}/{n}" for t in spec.tanks for n in NUMBERS
            if not (n == "fill" and t.drain == "motor") and not (n == "flow"
                                                                 and t.drain != "flow")]


def liquid_per_length(vehicle, values: dict) -> np.ndarray:
    """The tanks' lift-off liquid spread over their segments (kg/m, `n_elem`; ``values``
    from :func:`tank_values`): what comes off the segments' ``rhoA`` for the beam."""
    out = np.zeros(vehicle.mesh.n_elem)
    for tank in vehicle.tanks:
        out[tank.elements] = values[f"tanks/{tank.name}/liquid"] / tank.segment_length
    return out


@dataclass(frozen=True)
class TankStates:
    """The tanks' models at a batch of states: the fixed masses and their stations
    (`batch x n_tanks`), and per slosh coordinate (`batch x P`, ``P`` the modes of all
    tanks, tank by tank) its mass, stiffness, damping and station."""

    fixed_mass: np.ndarray
    fixed_station: np.ndarray
    mass: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    station: np.ndarray
    liquid: np.ndarray  # batch x n_tanks (kg)
    column: np.ndarray  # batch x n_tanks: rho pi R^2 (kg/m of depth)

    @property
    def size(self) -> int:
        return int(self.mass.shape[1])


def tank_states(vehicle, state) -> TankStates:
    """The tanks' equivalent mechanical models at every state of ``state`` (flattened
    sample-major: `n_states`)."""
    n, m = state.mach.shape
    flat = lambda a: np.broadcast_to(np.asarray(a, dtype=float), (n, m)).reshape(-1)  # noqa: E731

    def number(tank: Tank, name: str) -> np.ndarray:
        key = f"tanks/{tank.name}/{name}"
        fleet = state.fleet
        if fleet is not None and key in fleet.varied:
            return np.repeat(np.asarray(fleet.values[key], dtype=float), m)
        value = fleet.values[key] if fleet is not None else vehicle.tank_values[key]
        return np.full(n * m, float(value))

    burned, a, time = flat(state.burned), flat(state.sensed_acceleration), flat(state.time)
    out = {k: [] for k in ("fixed_mass", "fixed_station", "mass", "stiffness", "damping",
                           "station", "liquid", "column")}
    for tank in vehicle.tanks:
        R, rho, zeta = (number(tank, k) for k in ("radius", "density", "damping"))
        liquid, s = _model(tank, R, rho, number(tank, "liquid"), a, burned,
                           number(tank, "flow") * time)
        out["fixed_mass"].append(s.fixed_mass)
        out["fixed_station"].append(tank.bottom - s.fixed_height)
        out["mass"].append(s.mass)
        out["stiffness"].append(s.mass * s.frequency**2)
        out["damping"].append(2 * zeta[:, None] * s.mass * s.frequency)
        out["station"].append(tank.bottom - s.height)
        out["liquid"].append(liquid)
        out["column"].append(rho * np.pi * R**2)
    stack = {k: np.stack(v, axis=1) for k, v in out.items()
             if k in ("fixed_mass", "fixed_station", "liquid", "column")}
    joined = {k: np.concatenate(v, axis=1) for k, v in out.items()
              if k in ("mass", "stiffness", "damping", "station")}
    return TankStates(**stack, **joined)


def _model(tank: Tank, radius, density, start, acceleration, burned, flowed=0.0):
    """A tank's liquid left (kg: the lift-off's ``start`` less the burn's share of
    ``burned`` and the ``flowed`` of its own flow, never below :data:`EMPTY` of it) and
    its equivalent mechanical model under ``acceleration`` (:func:`cylinder`)."""
    liquid = np.maximum(start - tank.share * burned - flowed, EMPTY * start)
    depth = liquid / (density * np.pi * radius**2)
    return liquid, cylinder(radius, depth, density, acceleration, tank.modes)


def column_moment(bottom: float, liquid, column):
    """``m_L x_L`` of a liquid column (kg m from the nose): ``liquid`` kg in a tank of
    ``column`` kg per metre of depth (``rho pi R^2``) whose bottom is at ``bottom``, its
    centre ``x_b - h / 2``."""
    return liquid * (bottom - liquid / column / 2)


def liquid_columns(vehicle, state) -> tuple[np.ndarray, np.ndarray]:
    """The tanks' liquid at each state (`n_states`, kg, summed) and its moment about the
    nose (kg m; each column at its centre ``x_b - h / 2``)."""
    ts = tank_states(vehicle, state)
    n = ts.liquid.shape[0]
    mass, moment = np.zeros(n), np.zeros(n)
    for i, tank in enumerate(vehicle.tanks):
        mass += ts.liquid[:, i]
        moment += column_moment(tank.bottom, ts.liquid[:, i], ts.column[:, i])
    return mass, moment


def _readers(vehicle, stations: np.ndarray, basis: torch.Tensor | None) -> torch.Tensor:
    """The readers of ``w`` at ``stations`` (`batch x j`) in the structure's coordinates:
    `batch x j x n` (``basis``: `ndof x k` shared or `batch x ndof x k`)."""
    batch, j = stations.shape
    e = torch.as_tensor(vehicle.mesh.readers(stations.reshape(-1)), dtype=DTYPE)
    e = e.reshape(batch, j, -1)
    return e if basis is None else e @ basis


def frozen_liquid(vehicle, burned: float = 0.0) -> torch.Tensor:
    """The tanks' liquid frozen onto the structure where its model puts it (the fixed
    and the slosh masses at their stations), with ``burned`` kg of propellant gone
    (default none: lift-off; a ``drain: motor`` tank's liquid goes with it): a mass
    matrix, `ndof x ndof`, for the reduced route's basis and a test article (the
    structure with its liquid, as a beam is with its propellant)."""
    n = vehicle.mesh.ndof
    M = torch.zeros(n, n, dtype=DTYPE)
    for tank in vehicle.tanks:
        key = f"tanks/{tank.name}"
        R, rho = vehicle.tank_values[f"{key}/radius"], vehicle.tank_values[f"{key}/density"]
        _, s = _model(tank, R, rho, vehicle.tank_values[f"{key}/liquid"], 0.0, burned)
        stations = tank.bottom - np.concatenate([[s.fixed_height], s.height])
        e = torch.as_tensor(vehicle.mesh.readers(stations), dtype=DTYPE)
        masses = torch.as_tensor(np.concatenate([[s.fixed_mass], s.mass]), dtype=DTYPE)
        M += (e.T * masses) @ e
    return M


def augment(vehicle, state, m: Matrices, basis: torch.Tensor | None = None
            ) -> tuple[Matrices, TankStates, torch.Tensor]:
    """The structure's matrices ``m`` (`batch x n x n`) with the tanks (module
    docstring): `batch x (n + P) x (n + P)`; the tanks' states and the readers of the
    slosh masses' stations (`batch x P x n`)."""
    t = lambda a: torch.as_tensor(np.asarray(a, dtype=float), dtype=DTYPE)  # noqa: E731
    ts = tank_states(vehicle, state)
    batch, n = m.M.shape[0], m.M.shape[-1]
    P = ts.size
    r0 = _readers(vehicle, ts.fixed_station, basis)  # batch x n_tanks x n
    r = _readers(vehicle, ts.station, basis)  # batch x P x n
    out = []
    for X, per in ((m.M, None), (m.C, t(ts.damping)), (m.K, t(ts.stiffness))):
        A = torch.zeros(batch, n + P, n + P, dtype=DTYPE)
        A[:, :n, :n] = X
        if per is None:  # the fixed liquid on the structure, the slosh masses their own
            A[:, :n, :n] += (r0.transpose(1, 2) * t(ts.fixed_mass)[:, None, :]) @ r0
            A[:, n:, n:] = torch.diag_embed(t(ts.mass))
        else:  # the springs (dashpots) between the masses and the wall beside them
            A[:, :n, :n] += (r.transpose(1, 2) * per[:, None, :]) @ r
            A[:, :n, n:] = -(r.transpose(1, 2) * per[:, None, :])
            A[:, n:, :n] = -(per[:, :, None] * r)
            A[:, n:, n:] = torch.diag_embed(per)
        out.append(A)
    return Matrices(*out), ts, r


def coordinates(n: int, P: int, reduced: bool) -> tuple[str, ...]:
    """Each coordinate's kind with ``P`` slosh coordinates after the structure's ``n``:
    a basis' two rigid modes and its bending modes, or the mesh's dofs (``structure``:
    its poles told apart by modulus, the four lowest rigid)."""
    structure = ("rigid",) * 2 + ("bending",) * (n - 2) if reduced else ("structure",) * n
    return (*structure, *("slosh",) * P)


class PaddedCoupling:
    """A reduced route's coupling to the complement (:class:`fem.eigen.Coupling`) read
    with the tanks' coordinates after the basis' ``k``: the complement sees the beam
    part of a vector (the tanks' own terms stay in the retained modes)."""

    def __init__(self, coupling, k: int):
        self.coupling, self.k = coupling, k

    def residuals(self, rows, y, yl, z):
        return self.coupling.residuals(rows, y[:, : self.k], yl[:, : self.k], z)

    def diagonal(self, rows):
        return self.coupling.diagonal(rows)


def with_slosh(r, slosh: torch.Tensor, reduced: bool):
    """A beam's loop readings (:class:`fem.flight.loop.parts.Readings`, `n` coordinates)
    with the slosh coordinates after them (``slosh``: their stations' readers, `batch x
    P x n`): the gimbal forces none and the sensors read none of them; in the rigid
    motions (the schedule's rigid pitch) each slosh mass moves with the wall beside it;
    the coordinates named (:func:`coordinates`)."""
    from dataclasses import replace

    n, P = r.G.shape[1], slosh.shape[1]

    def pad(a: torch.Tensor, axis: int) -> torch.Tensor:
        zeros = torch.zeros(*a.shape[:axis], P, *a.shape[axis + 1:], dtype=a.dtype)
        return torch.cat([a, zeros], dim=axis)

    rigid = lambda v: torch.cat([v, (slosh @ v[..., None])[..., 0]], dim=1)  # noqa: E731
    return replace(r, G=pad(r.G, 1), sensors=pad(r.sensors, 2), phi=rigid(r.phi),
                   trans=None if r.trans is None else rigid(r.trans),
                   coordinates=coordinates(n, P, reduced))
