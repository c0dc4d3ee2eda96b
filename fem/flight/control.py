"""The attitude loop of a controlled vehicle (spec section 12) as a state block.

At each flight state the vehicle's ``control`` block becomes a
:class:`fem.feedback.Feedback`: the engine gimbal acts on the structure, the attitude
sensor and the rate gyro read it at their stations, and between them a PD law (the
gyro optionally with its own second-order dynamics ``G_g``), an optional integral term,
the filter chain, an optional Pade delay and the actuator::

    u0 = gain_scale (K_p theta(x_s) + K_d G_g(s) theta'(x_r)),    theta(x) = -w_x(x)
    delta_c = F(s) u0          ((s + K_I) / s, the filters and lags, then the delay)
    delta'' + 2 zeta_a omega_a delta' + omega_a^2 delta = omega_a^2 delta_c
          (or first order: delta' = omega_a (delta_c - delta))
    f = b delta + h delta''                               (force on the structure)

with ``b = f_t e_w(x_g)`` (the thrust turned by ``delta``: positive pitches the nose
down) and, for the nozzle as a rigid body pinned at ``x_g`` ("tail wags dog"; mass
``m_e`` at ``l_e`` behind the gimbal, inertia ``I_e`` about its centre; its mass is
part of the segments'), ``h = m_e l_e e_w(x_g) + (m_e l_e^2 + I_e) e_s(x_g)``: the
Lagrange equations of the nozzle with its angle prescribed. The lateral force at the
gimbal is ``(f_t + m_e l_e s^2) delta``, zero at ``s = +-i sqrt(f_t / (m_e l_e))``.

The block's states are ``z = [gyro, integral, filter and delay states, delta,
delta']`` (``delta'`` not with a first-order actuator), its outputs ``u = [delta,
delta'']``. Whatever the plant (a beam's mesh or modes, a data book's coordinates), it
hands the loop its :class:`Readings` and :func:`assemble` builds the same parts.
The gains are given (constants or tables against Mach) or scheduled by the
rigid-body rule of the spec: project the state's ``M, C, K`` on the rigid rotation
about the instantaneous centre of mass ``phi_theta`` (``theta = 1`` at every station)
and place the rigid pitch poles at ``omega_c``, ``zeta_c``. Every number of the block
is a vehicle path ``control/...`` (:func:`control_numbers`), so a campaign may vary it
sample by sample.
"""

from dataclasses import dataclass, replace

import numpy as np
import torch

from fem.assembly import DTYPE, Matrices
from fem.feedback import Feedback
from fem.flight.control_paths import FILTER_NUMBERS, control_numbers
from lvstab.errors import InputError

REQUIREMENTS = ("rigid_gain_db", "rigid_phase_deg", "bending_gain_db", "bending_phase_deg")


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


@dataclass(frozen=True)
class Readings:
    """What a plant gives the loop at a batch of states, in its own coordinates (`n`:
    a mesh's dofs, a basis' modes, or a data book's rigid and bending coordinates):
    the force shapes ``G`` (`batch x n x 2`: per unit gimbal angle ``b``, per unit
    gimbal acceleration ``h``), the sensors' readings of the attitude and of the rate
    gyro's station ``sensors`` (`batch x 2 x n`: each row the attitude ``theta`` that
    station reads per unit coordinate), the rigid pitch rotation about the centre of
    mass ``phi`` (`batch x n`, ``theta = 1``) and the rigid translation ``trans``
    (`batch x n`; None: a body-frame plant whose translation the pitch does not see)."""

    G: torch.Tensor
    sensors: torch.Tensor
    phi: torch.Tensor
    trans: torch.Tensor | None
    coordinates: tuple[str, ...] | None = None  # each coordinate's kind; None: by modulus


@dataclass(frozen=True)
class LoopParts:
    """The loop at a batch of states, in the structure's coordinates (full dofs or a
    basis' modes): force shapes ``G`` (`batch x n x 2`: ``b``, ``h``), sensors ``S_q``,
    ``S_v`` (`batch x 2 x n`), the gains ``Ky = gain_scale [K_p, K_d]`` (`batch x 2`),
    the filter chain as sections ``(b2, b1, b0, a1, a0)`` (each `batch`), the actuator
    ``omega_a``, ``zeta_a`` (`batch`), the rigid pitch projections ``J, d, k, g``
    (`batch`) the schedule used, the actuator's order, and the rate gyro's own dynamics
    ``gyro = (omega_g, zeta_g)`` (`batch` each; None: an ideal gyro)."""

    G: torch.Tensor
    S_q: torch.Tensor
    S_v: torch.Tensor
    Ky: torch.Tensor
    sections: list
    omega_a: torch.Tensor
    zeta_a: torch.Tensor
    rigid: dict

    actuator_order: int = 2
    gyro: tuple | None = None
    coordinates: tuple[str, ...] | None = None  # ``rigid``, ``bending``, ``slosh`` per dof

    def rows(self, rows: torch.Tensor) -> "LoopParts":
        """The parts of the states ``rows`` (`k` indices, repeats allowed)."""
        idx = rows.numpy()
        return replace(self, G=self.G[rows], S_q=self.S_q[rows], S_v=self.S_v[rows],
                       Ky=self.Ky[rows],
                       sections=[tuple(np.asarray(a)[idx] for a in sec) for sec in self.sections],
                       omega_a=self.omega_a[rows], zeta_a=self.zeta_a[rows],
                       rigid={k: v[rows] for k, v in self.rigid.items()},
                       gyro=None if self.gyro is None else tuple(x[rows] for x in self.gyro))

    def weights(self, s: torch.Tensor) -> torch.Tensor:
        """The law's weight of each sensor at ``s``: ``[K_y0, K_y1 G_g(s)]`` with the rate
        gyro's ``G_g = omega_g^2 / (s^2 + 2 zeta_g omega_g s + omega_g^2)`` (1 when
        ideal): `batch x m x 2` complex."""
        Ky = self.Ky[:, None, :].to(torch.complex128).expand(-1, s.shape[1], -1).clone()
        if self.gyro is not None:
            w, z = (x[:, None] for x in self.gyro)
            Ky[..., 1] = Ky[..., 1] * w * w / (s * s + 2 * z * w * s + w * w)
        return Ky

    def law_stage(self) -> tuple[torch.Tensor, ...]:
        """From the sensors' two readings to the actuator's command: the gyro's dynamics
        (if any) on the rate channel, the weighted sum, the chain of sections, as one
        state space ``(A, B, C, D)``: `batch x n x n`, `batch x n x 2`, `batch x 1 x n`,
        `batch x 1 x 2`."""
        batch = self.Ky.shape[0]
        A_f, B_f, C_f, D_f = _series(self.sections, batch)
        Ky = self.Ky[:, None, :]  # batch x 1 x 2
        if self.gyro is None:
            return A_f, B_f @ Ky, C_f, D_f @ Ky
        w, z = self.gyro
        A_g = torch.zeros(batch, 2, 2, dtype=DTYPE)  # g'' + 2 z w g' + w^2 g = w^2 y_rate
        A_g[:, 0, 1] = 1.0
        A_g[:, 1, 0], A_g[:, 1, 1] = -w * w, -2 * z * w
        B_g = torch.zeros(batch, 2, 2, dtype=DTYPE)
        B_g[:, 1, 1] = w * w
        C_g = torch.zeros(batch, 1, 2, dtype=DTYPE)  # u0 = K_p y_att + K_d g
        C_g[:, 0, 0] = self.Ky[:, 1]
        D_g = torch.zeros(batch, 1, 2, dtype=DTYPE)
        D_g[:, 0, 0] = self.Ky[:, 0]
        nf = A_f.shape[-1]
        A = torch.zeros(batch, 2 + nf, 2 + nf, dtype=DTYPE)
        A[:, :2, :2] = A_g
        A[:, 2:, :2] = B_f @ C_g
        A[:, 2:, 2:] = A_f
        return (A, torch.cat([B_g, B_f @ D_g], dim=1), torch.cat([D_f @ C_g, C_f], dim=2),
                D_f @ D_g)

    def chain(self, s: torch.Tensor) -> torch.Tensor:
        """``F(s)`` of the filters and delay at points ``s`` (`batch x m` complex)."""
        out = torch.ones_like(s)
        for section in self.sections:
            c = [torch.as_tensor(a, dtype=DTYPE)[:, None] for a in section]
            if len(c) == 3:  # first order: (b1 s + b0) / (s + a0)
                out = out * (c[0] * s + c[1]) / (s + c[2])
            else:
                out = out * (c[0] * s * s + c[1] * s + c[2]) / (s * s + c[3] * s + c[4])
        return out

    def actuator(self, s: torch.Tensor) -> torch.Tensor:
        """``omega_a^2 / (s^2 + 2 zeta_a omega_a s + omega_a^2)``, or ``omega_a / (s +
        omega_a)`` for a first-order actuator, at ``s`` (`batch x m`)."""
        w, z = self.omega_a[:, None], self.zeta_a[:, None]
        if self.actuator_order == 1:
            return w / (s + w)
        return w * w / (s * s + 2 * z * w * s + w * w)

    def feedback(self) -> Feedback:
        """The loop as a state block (module docstring)."""
        batch = self.Ky.shape[0]
        A_f, B_f, C_f, D_f = self.law_stage()
        nf = A_f.shape[-1]
        if self.actuator_order == 1:
            return self._first_order_feedback(A_f, B_f, C_f, D_f)
        w2 = (self.omega_a**2)[:, None, None]
        two_zw = (2 * self.zeta_a * self.omega_a)[:, None, None]
        nz = nf + 2
        A = torch.zeros(batch, nz, nz, dtype=DTYPE)
        A[:, :nf, :nf] = A_f
        A[:, nf, nf + 1] = 1.0
        accel = torch.cat([w2 * C_f, -w2, -two_zw], dim=2)  # delta'' row: batch x 1 x nz
        A[:, nf + 1 : nf + 2, :] = accel
        B = torch.zeros(batch, nz, 2, dtype=DTYPE)
        B[:, :nf, :] = B_f
        B[:, nf + 1 : nf + 2, :] = w2 * D_f
        C = torch.zeros(batch, 2, nz, dtype=DTYPE)
        C[:, 0, nf] = 1.0
        C[:, 1:2, :] = accel
        D = torch.zeros(batch, 2, 2, dtype=DTYPE)
        D[:, 1:2, :] = w2 * D_f
        return Feedback(self.G, self.S_q, self.S_v, A, B, C, D)

    def _first_order_feedback(self, A_f, B_f, C_f, D_f) -> Feedback:
        """The block with the actuator ``delta' = omega_a (delta_c - delta)``: states ``[filter
        states, delta]``, outputs ``[delta, 0]`` (no gimbal acceleration: the nozzle's
        inertia term ``h`` must be zero, :meth:`Loop.law` refuses it otherwise)."""
        batch, nf = A_f.shape[0], A_f.shape[-1]
        w = self.omega_a[:, None, None]
        A = torch.zeros(batch, nf + 1, nf + 1, dtype=DTYPE)
        A[:, :nf, :nf] = A_f
        A[:, nf : nf + 1, :] = torch.cat([w * C_f, -w], dim=2)
        B = torch.zeros(batch, nf + 1, 2, dtype=DTYPE)
        B[:, :nf, :] = B_f
        B[:, nf : nf + 1, :] = w * D_f
        C = torch.zeros(batch, 2, nf + 1, dtype=DTYPE)
        C[:, 0, nf] = 1.0
        D = torch.zeros(batch, 2, 2, dtype=DTYPE)
        return Feedback(self.G, self.S_q, self.S_v, A, B, C, D)

    def block_poles(self) -> torch.Tensor:
        """The block's own poles (actuator, filters, delay): `batch x n_z` complex."""
        return torch.linalg.eigvals(self.feedback().A)


def _series(sections: list, batch: int) -> tuple[torch.Tensor, ...]:
    """The chain of sections (second order ``(b2, b1, b0, a1, a0)``, first order ``(b1,
    b0, a0)``) as one state space ``(A, B, C, D)`` (controllable canonical form per
    section, in series): `batch x n x n`, `batch x n x
    1`, `batch x 1 x n`, `batch x 1 x 1`."""
    A = torch.zeros(batch, 0, 0, dtype=DTYPE)
    B = torch.zeros(batch, 0, 1, dtype=DTYPE)
    C = torch.zeros(batch, 1, 0, dtype=DTYPE)
    D = torch.ones(batch, 1, 1, dtype=DTYPE)
    t = lambda a: torch.as_tensor(np.broadcast_to(a, (batch,)).copy(), dtype=DTYPE)  # noqa: E731
    for section in sections:
        if len(section) == 3:  # (b1 s + b0) / (s + a0): one state
            b1, b0, a0 = (t(a) for a in section)
            A2 = -a0[:, None, None]
            B2 = torch.ones(batch, 1, 1, dtype=DTYPE)
            C2 = (b0 - b1 * a0)[:, None, None]
            D2 = b1[:, None, None]
        else:
            b2, b1, b0, a1, a0 = (t(a) for a in section)
            A2 = torch.zeros(batch, 2, 2, dtype=DTYPE)
            A2[:, 0, 1] = 1.0
            A2[:, 1, 0], A2[:, 1, 1] = -a0, -a1
            B2 = torch.zeros(batch, 2, 1, dtype=DTYPE)
            B2[:, 1, 0] = 1.0
            C2 = torch.stack([b0 - b2 * a0, b1 - b2 * a1], dim=1)[:, None, :]
            D2 = b2[:, None, None]
        n, k = A.shape[-1], A2.shape[-1]
        A_new = torch.zeros(batch, n + k, n + k, dtype=DTYPE)
        A_new[:, :n, :n] = A
        A_new[:, n:, :n] = B2 @ C
        A_new[:, n:, n:] = A2
        A, B, C, D = (A_new, torch.cat([B, B2 @ D], dim=1), torch.cat([D2 @ C, C2], dim=2),
                      D2 @ D)
    return A, B, C, D


class Loop:
    """A controlled vehicle's loop: :meth:`parts` at flight states.

    Built once per vehicle; the states' own numbers come from the fleet (a campaign's
    samples may vary any ``control/...`` path).
    """

    def __init__(self, vehicle):
        spec = vehicle.spec.control
        if spec is None:
            raise InputError("control: the vehicle file has no control block")
        if vehicle.mesh.n_rigid != 2:
            raise InputError("control: the attitude loop needs a free-free vehicle")
        self.vehicle, self.spec = vehicle, spec
        self.nominal = control_numbers(vehicle.spec)
        mesh = vehicle.mesh
        n_nodes = mesh.n_elem + 1
        full_t = np.zeros(mesh.n_dof_full)
        full_t[: 2 * n_nodes : 2] = 1.0
        full_r = np.zeros(mesh.n_dof_full)  # w = -x, w_x = -1: theta = 1 about the nose
        full_r[: 2 * n_nodes : 2] = -mesh.x_nodes
        full_r[1 : 2 * n_nodes : 2] = -1.0
        self.translation, self.rotation = full_t[mesh.free], full_r[mesh.free]
        self._readers: dict[tuple[float, int], np.ndarray] = {}

    @property
    def requirements(self) -> dict[str, float]:
        """The margins' requirements (dB, degrees); a vehicle with tanks adds its slosh
        modes' (``slosh_gain_db``, ``slosh_phase_deg``)."""
        r = self.spec.requirements
        names = REQUIREMENTS + (("slosh_gain_db", "slosh_phase_deg") if self.vehicle.tanks
                                else ())
        return {name: float(getattr(r, name)) for name in names}

    def law(self, fleet, sample: np.ndarray, mach: np.ndarray) -> Law:
        """The loop's numbers at states of the fleet's samples ``sample`` (`batch`) at
        Mach numbers ``mach`` (`batch`)."""
        def get(name: str) -> np.ndarray:
            key = f"control/{name}"
            if fleet is not None and key in fleet.varied:
                return np.asarray(fleet.values[key], dtype=float)[sample]
            return np.full(sample.shape, self.nominal[key])
        stations = tuple(get(n) for n in ("gimbal_station", "attitude_sensor", "rate_gyro"))
        return block_law(self.spec, get, np.asarray(mach, dtype=float), stations)

    def _reader(self, x: float, order: int) -> np.ndarray:
        key = (float(x), order)
        if key not in self._readers:
            self._readers[key] = self.vehicle.mesh.reader(float(x), order)
        return self._readers[key]

    def _readers_at(self, stations: np.ndarray, order: int) -> np.ndarray:
        """Reader vectors at each state's station: `batch x ndof` (each station's once:
        a sample's states share theirs)."""
        values, inverse = np.unique(np.asarray(stations, dtype=float), return_inverse=True)
        return np.stack([self._reader(x, order) for x in values])[inverse.reshape(-1)]

    def parts(self, law: Law, m: Matrices, thrust: np.ndarray, x_cg: np.ndarray,
              basis: torch.Tensor | None = None) -> LoopParts:
        """The loop at states with matrices ``m`` (`batch x n x n`: full dofs, or the
        modes of ``basis``, `ndof x k` shared or `batch x ndof x k`), thrust ``f_t``
        and centre of mass ``x_cg`` (m from the nose), each `batch`."""
        return assemble(law, m, self.readings(law, thrust, x_cg, basis))

    def readings(self, law: Law, thrust: np.ndarray, x_cg: np.ndarray,
                 basis: torch.Tensor | None = None) -> Readings:
        """The beam's :class:`Readings` at the law's stations (:meth:`parts`)."""
        t = lambda a: torch.as_tensor(np.asarray(a, dtype=float), dtype=DTYPE)  # noqa: E731
        e_wg = t(self._readers_at(law.gimbal, 0))
        e_sg = t(self._readers_at(law.gimbal, 1))
        e_ss = t(self._readers_at(law.attitude_sensor, 1))
        e_sr = t(self._readers_at(law.rate_gyro, 1))
        m_e, l_e, I_e = (t(a)[:, None] for a in (law.engine_mass, law.engine_arm,
                                                 law.engine_inertia))
        b = t(thrust)[:, None] * e_wg
        h = m_e * l_e * e_wg + (m_e * l_e * l_e + I_e) * e_sg
        phi = t(x_cg)[:, None] * t(self.translation)[None] + t(self.rotation)[None]
        trans = t(self.translation)[None].expand(len(x_cg), -1)
        vectors = torch.stack([b, h, -e_ss, -e_sr, phi, trans], dim=1)  # batch x 6 x ndof
        if basis is not None:
            Phi = basis if basis.ndim == 3 else basis[None].expand(len(x_cg), -1, -1)
            b_h = vectors[:, :2] @ Phi  # the forces' generalised components: Phi^T f
            sensors = vectors[:, 2:4] @ Phi
            # the rigid motions lie in the span of the basis' two rigid modes (its first
            # columns span w = a + b x): their coordinates by a 2 x 2 normal equation,
            # zero on the elastic modes
            rigid_modes = Phi[:, :, :2]
            gram = rigid_modes.transpose(1, 2) @ rigid_modes
            coords = torch.linalg.solve(gram, rigid_modes.transpose(1, 2)
                                        @ vectors[:, 4:].transpose(1, 2))
            rigid = torch.zeros(len(x_cg), Phi.shape[-1], 2, dtype=DTYPE)
            rigid[:, :2] = coords
            phi, trans = rigid[..., 0], rigid[..., 1]
        else:
            b_h, sensors = vectors[:, :2], vectors[:, 2:4]
        return Readings(b_h.transpose(1, 2), sensors, phi, trans)


def assemble(law: Law, m: Matrices, r: Readings) -> LoopParts:
    """The loop at states with matrices ``m`` and a plant's readings ``r``: whatever the
    plant (a beam's mesh or modes, a data book), the same gains, schedule, filters and
    actuator (module docstring)."""
    t = lambda a: torch.as_tensor(np.asarray(a, dtype=float), dtype=DTYPE)  # noqa: E731
    batch, n = r.G.shape[0], r.G.shape[1]
    zero = torch.zeros(batch, 1, n, dtype=DTYPE)
    S_q = torch.cat([r.sensors[:, :1], zero], dim=1)
    S_v = torch.cat([zero, r.sensors[:, 1:2]], dim=1)
    phi = r.phi
    at_phi = applied(m, phi)  # M phi, C phi, K phi: for the rigid numbers and the gains
    rigid = {"J": dot(phi, at_phi[0]), "d": dot(phi, at_phi[1]), "k": dot(phi, at_phi[2]),
             "g": -(phi * r.G[:, :, 0]).sum(1)}
    if law.gains is None:
        J, k = rigid["J"], rigid["k"]
        rule = torch.maximum(t(law.omega_c_minimum), t(law.omega_c_factor)
                             * torch.sqrt(torch.clamp(-k / J, min=0.0)))
        omega_c = torch.where(torch.isfinite(t(law.omega_c)), t(law.omega_c), rule)
        gains = scheduled_gains(m, phi, r.trans, r.G[:, :, 0], omega_c, t(law.zeta_c),
                                at_phi)
    else:
        omega_c = torch.full_like(rigid["J"], torch.nan)
        gains = t(law.gains)
    Ky = t(law.gain_scale)[:, None] * gains
    gyro = None if law.gyro is None else tuple(t(x) for x in law.gyro)
    return LoopParts(r.G, S_q, S_v, Ky, _sections(law), t(law.omega_a), t(law.zeta_a),
                     {**rigid, "omega_c": omega_c, "zeta_c": t(law.zeta_c)},
                     law.actuator_order, gyro, r.coordinates)


def applied(m: Matrices, v: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """``M v``, ``C v`` and ``K v`` of each batch member (`batch x n` each)."""
    return tuple((X @ v[..., None])[..., 0] for X in (m.M, m.C, m.K))


def dot(u: torch.Tensor, Xv: torch.Tensor) -> torch.Tensor:
    """``u^T (X v)`` of each batch member (`batch x n` both, ``Xv`` from :func:`applied`):
    `batch`. Products in a fixed order: a three-operand ``einsum`` lets opt_einsum pick
    its contraction order by iterating sets, so the round-off would follow the process's
    hash seed (a dask worker's result its own)."""
    return (Xv * u).sum(-1)


def scheduled_gains(m: Matrices, phi: torch.Tensor, trans: torch.Tensor | None,
                    b: torch.Tensor, omega_c: torch.Tensor, zeta_c: torch.Tensor,
                    at_phi: tuple[torch.Tensor, ...] | None = None) -> torch.Tensor:
    """``K_p, K_d`` (`batch x 2`) that put the rigid vehicle's closed-loop pitch pair at
    ``s_c = omega_c (-zeta_c + i sqrt(1 - zeta_c^2))`` (ideal actuator, no filter).

    The rigid vehicle is its rotation ``phi`` about the centre of mass and its
    translation ``trans`` (mass-orthogonal): with ``a(s) = t^T P(s) t``, ``e(s) =
    t^T P(s) phi``, ``c(s) = phi^T P(s) t``, ``Q(s) = phi^T P(s) phi`` (``P = s^2 M + s C
    + K``), ``beta = t^T b`` and ``g = -phi^T b``, the loop ``delta = K_p theta + K_d
    theta'`` makes ``det = a (Q + g K(s)) - c (e - beta K(s))`` with ``K(s) = K_p + K_d
    s``, so ``K(s_c) = (c e - a Q) / (g a + beta c)`` at ``s_c``: two real equations for
    the two gains. Without the translation's coupling into the pitch (``c = 0``: the
    body-frame model) this is the spec's rule ``K_p = (J omega_c^2 - k) / g``, ``K_d =
    (2 zeta_c omega_c J - d) / g``; the paper's velocity terms couple them (``phi^T C_1
    t = -c m``), and the spec's rule would misplace the pair (by 60 % at lift-off).
    ``trans`` None (a body-frame plant, a data book's): ``K(s_c) = -Q / g``.
    ``at_phi``: :func:`applied` of ``phi``, if at hand.
    """
    s = torch.complex(-zeta_c * omega_c, omega_c * torch.sqrt(torch.clamp(1 - zeta_c**2,
                                                                         min=0.0)))
    cplx = torch.complex128

    def pencil(u: torch.Tensor, at_v: tuple[torch.Tensor, ...]) -> torch.Tensor:
        """``u^T P(s_c) v`` from ``at_v = applied(m, v)``."""
        return (s * s * dot(u, at_v[0]).to(cplx) + s * dot(u, at_v[1]).to(cplx)
                + dot(u, at_v[2]).to(cplx))

    at_phi = applied(m, phi) if at_phi is None else at_phi
    Q, g = pencil(phi, at_phi), -(phi * b).sum(1).to(cplx)
    if trans is None:
        R = -Q / g
    else:
        at_trans = applied(m, trans)
        a, e, c = pencil(trans, at_trans), pencil(trans, at_phi), pencil(phi, at_trans)
        beta = (trans * b).sum(1).to(cplx)
        R = (c * e - a * Q) / (g * a + beta * c)
    K_d = R.imag / s.imag
    return torch.stack([R.real - K_d * s.real, K_d], dim=1)


def _sections(law: Law) -> list:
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


def centre_of_mass(vehicle, state) -> np.ndarray:
    """Each state's centre of mass (m from the nose; `n_states`, flattened
    sample-major), from the coefficient table's mass per length (the beam's), the point
    masses and the tanks' liquid."""
    from fem.flight.coefficients import TABLE, spatial_fields

    n, m = state.mach.shape
    b = np.asarray(state.burned, dtype=float).reshape(-1)
    fields = spatial_fields(vehicle, state.fleet)
    rhoA = TABLE.input("rhoA", fields, {"one": np.ones_like(b), "minus_b": -b},
                       np.repeat(np.arange(n), m))
    mesh = vehicle.mesh
    mass = rhoA * mesh.lengths
    nodes, points, _ = mesh.point_nodes  # the point masses: fixed in flight
    moment = (mass * (mesh.x_nodes[:-1] + mesh.lengths / 2)).sum(1) + points @ mesh.x_nodes[nodes]
    total = mass.sum(1) + points.sum()
    if vehicle.tanks:  # the liquid columns, at their states' depths
        from fem.flight.tanks import liquid_columns

        liquid, liquid_moment = liquid_columns(vehicle, state)
        moment, total = moment + liquid_moment, total + liquid
    return moment / total

