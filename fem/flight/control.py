"""The attitude loop of a controlled vehicle (spec section 12) as a state block.

At each flight state the vehicle's ``control`` block becomes a
:class:`fem.feedback.Feedback`: the engine gimbal acts on the structure, the attitude
sensor and the rate gyro read it at their stations, and between them a PD law, the
filter chain, an optional Pade delay and the second-order actuator::

    u0 = gain_scale (K_p theta(x_s) + K_d theta'(x_r)),    theta(x) = -w_x(x)
    delta_c = F(s) u0                                     (filters, then the delay)
    delta'' + 2 zeta_a omega_a delta' + omega_a^2 delta = omega_a^2 delta_c
    f = b delta + h delta''                               (force on the structure)

with ``b = f_t e_w(x_g)`` (the thrust turned by ``delta``: positive pitches the nose
down) and, for the nozzle as a rigid body pinned at ``x_g`` ("tail wags dog"; mass
``m_e`` at ``l_e`` behind the gimbal, inertia ``I_e`` about its centre; its mass is
part of the segments'), ``h = m_e l_e e_w(x_g) + (m_e l_e^2 + I_e) e_s(x_g)``: the
Lagrange equations of the nozzle with its angle prescribed. The lateral force at the
gimbal is ``(f_t + m_e l_e s^2) delta``, zero at ``s = +-i sqrt(f_t / (m_e l_e))``.

The block's states are ``z = [filter and delay states, delta, delta']``, its outputs
``u = [delta, delta'']``. The gains are given (constants or tables against Mach) or
scheduled by the rigid-body rule of the spec: project the state's ``M, C, K`` on the
rigid rotation about the instantaneous centre of mass ``phi_theta``
(``theta = 1`` at every station) and place the rigid pitch poles at ``omega_c``,
``zeta_c``. Every number of the block is a vehicle path ``control/...``
(:func:`control_numbers`), so a campaign may vary it sample by sample.
"""

from dataclasses import dataclass

import numpy as np
import torch

from fem.assembly import DTYPE, Matrices
from fem.feedback import Feedback
from fem.flight.control_paths import control_numbers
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


@dataclass(frozen=True)
class LoopParts:
    """The loop at a batch of states, in the structure's coordinates (full dofs or a
    basis' modes): force shapes ``G`` (`batch x n x 2`: ``b``, ``h``), sensors ``S_q``,
    ``S_v`` (`batch x 2 x n`), the gains ``Ky = gain_scale [K_p, K_d]`` (`batch x 2`),
    the filter chain as sections ``(b2, b1, b0, a1, a0)`` (each `batch`), the actuator
    ``omega_a``, ``zeta_a`` (`batch`), and the rigid pitch projections ``J, d, k, g``
    (`batch`) the schedule used."""

    G: torch.Tensor
    S_q: torch.Tensor
    S_v: torch.Tensor
    Ky: torch.Tensor
    sections: list
    omega_a: torch.Tensor
    zeta_a: torch.Tensor
    rigid: dict

    def chain(self, s: torch.Tensor) -> torch.Tensor:
        """``F(s)`` of the filters and delay at points ``s`` (`batch x m` complex)."""
        out = torch.ones_like(s)
        for b2, b1, b0, a1, a0 in self.sections:
            b2, b1, b0, a1, a0 = (torch.as_tensor(a, dtype=DTYPE)[:, None]
                                  for a in (b2, b1, b0, a1, a0))
            out = out * (b2 * s * s + b1 * s + b0) / (s * s + a1 * s + a0)
        return out

    def actuator(self, s: torch.Tensor) -> torch.Tensor:
        """``omega_a^2 / (s^2 + 2 zeta_a omega_a s + omega_a^2)`` at ``s`` (`batch x m`)."""
        w, z = self.omega_a[:, None], self.zeta_a[:, None]
        return w * w / (s * s + 2 * z * w * s + w * w)

    def feedback(self) -> Feedback:
        """The loop as a state block (module docstring)."""
        batch = self.Ky.shape[0]
        A_f, B_f, C_f, D_f = _series(self.sections, batch)
        nf = A_f.shape[-1]
        w2 = (self.omega_a**2)[:, None, None]
        two_zw = (2 * self.zeta_a * self.omega_a)[:, None, None]
        Ky = self.Ky[:, None, :]  # batch x 1 x 2
        nz = nf + 2
        A = torch.zeros(batch, nz, nz, dtype=DTYPE)
        A[:, :nf, :nf] = A_f
        A[:, nf, nf + 1] = 1.0
        accel = torch.cat([w2 * C_f, -w2, -two_zw], dim=2)  # delta'' row: batch x 1 x nz
        A[:, nf + 1 : nf + 2, :] = accel
        B = torch.zeros(batch, nz, 2, dtype=DTYPE)
        B[:, :nf, :] = B_f @ Ky
        B[:, nf + 1 : nf + 2, :] = w2 * D_f @ Ky
        C = torch.zeros(batch, 2, nz, dtype=DTYPE)
        C[:, 0, nf] = 1.0
        C[:, 1:2, :] = accel
        D = torch.zeros(batch, 2, 2, dtype=DTYPE)
        D[:, 1:2, :] = w2 * D_f @ Ky
        return Feedback(self.G, self.S_q, self.S_v, A, B, C, D)

    def block_poles(self) -> torch.Tensor:
        """The block's own poles (actuator, filters, delay): `batch x n_z` complex."""
        return torch.linalg.eigvals(self.feedback().A)


def _series(sections: list, batch: int) -> tuple[torch.Tensor, ...]:
    """The chain of second-order sections as one state space ``(A, B, C, D)``
    (controllable canonical form per section, in series): `batch x n x n`, `batch x n x
    1`, `batch x 1 x n`, `batch x 1 x 1`."""
    A = torch.zeros(batch, 0, 0, dtype=DTYPE)
    B = torch.zeros(batch, 0, 1, dtype=DTYPE)
    C = torch.zeros(batch, 1, 0, dtype=DTYPE)
    D = torch.ones(batch, 1, 1, dtype=DTYPE)
    for b2, b1, b0, a1, a0 in sections:
        t = lambda a: torch.as_tensor(np.broadcast_to(a, (batch,)).copy(), dtype=DTYPE)  # noqa: E731
        b2, b1, b0, a1, a0 = (t(a) for a in (b2, b1, b0, a1, a0))
        A2 = torch.zeros(batch, 2, 2, dtype=DTYPE)
        A2[:, 0, 1] = 1.0
        A2[:, 1, 0], A2[:, 1, 1] = -a0, -a1
        B2 = torch.zeros(batch, 2, 1, dtype=DTYPE)
        B2[:, 1, 0] = 1.0
        C2 = torch.stack([b0 - b2 * a0, b1 - b2 * a1], dim=1)[:, None, :]
        D2 = b2[:, None, None]
        n = A.shape[-1]
        A_new = torch.zeros(batch, n + 2, n + 2, dtype=DTYPE)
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
        r = self.spec.requirements
        return {name: float(getattr(r, name)) for name in REQUIREMENTS}

    def law(self, fleet, sample: np.ndarray, mach: np.ndarray) -> Law:
        """The loop's numbers at states of the fleet's samples ``sample`` (`batch`) at
        Mach numbers ``mach`` (`batch`)."""
        def get(name: str) -> np.ndarray:
            key = f"control/{name}"
            if fleet is not None and key in fleet.varied:
                return np.asarray(fleet.values[key], dtype=float)[sample]
            return np.full(sample.shape, self.nominal[key])
        gains = None
        g = self.spec.gains
        if g != "scheduled":
            if g.mach is None:
                gains = np.stack([get("gains/K_p"), get("gains/K_d")], axis=1)
            else:
                gains = np.stack([np.interp(mach, g.mach, g.K_p), np.interp(mach, g.mach, g.K_d)],
                                 axis=1)
        filters = tuple((f.type, {name: get(f"filters/{i}/{name}") for name in
                                  ("omega", "zeta", "zeta_zero", "zeta_pole")
                                  if getattr(f, name) is not None})
                        for i, f in enumerate(self.spec.filters))
        return Law(get("gimbal_station"), get("attitude_sensor"), get("rate_gyro"),
                   get("delay"), get("gain_scale"), get("actuator/omega"),
                   get("actuator/zeta"), get("design/omega_c"), get("design/zeta_c"),
                   get("design/factor"), get("design/minimum"),
                   get("engine/mass"), get("engine/arm"), get("engine/inertia"), filters,
                   gains)

    def _reader(self, x: float, order: int) -> np.ndarray:
        key = (float(x), order)
        if key not in self._readers:
            self._readers[key] = self.vehicle.mesh.reader(float(x), order)
        return self._readers[key]

    def _readers_at(self, stations: np.ndarray, order: int) -> np.ndarray:
        """Reader vectors at each state's station: `batch x ndof`."""
        return np.stack([self._reader(x, order) for x in stations])

    def parts(self, law: Law, m: Matrices, thrust: np.ndarray, x_cg: np.ndarray,
              basis: torch.Tensor | None = None) -> LoopParts:
        """The loop at states with matrices ``m`` (`batch x n x n`: full dofs, or the
        modes of ``basis``, `ndof x k` shared or `batch x ndof x k`), thrust ``f_t``
        and centre of mass ``x_cg`` (m from the nose), each `batch`."""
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
            b_h, sensors, phi = vectors[:, :2], vectors[:, 2:4], vectors[:, 4]
        n = b_h.shape[-1]
        G = b_h.transpose(1, 2)  # batch x n x 2
        zero = torch.zeros(len(x_cg), 1, n, dtype=DTYPE)
        S_q = torch.cat([sensors[:, :1], zero], dim=1)
        S_v = torch.cat([zero, sensors[:, 1:2]], dim=1)
        rigid = {"J": bilinear(phi, m.M, phi), "d": bilinear(phi, m.C, phi),
                 "k": bilinear(phi, m.K, phi),
                 "g": -(phi * G[:, :, 0]).sum(1)}
        if law.gains is None:
            J, k = rigid["J"], rigid["k"]
            rule = torch.maximum(t(law.omega_c_minimum), t(law.omega_c_factor)
                                 * torch.sqrt(torch.clamp(-k / J, min=0.0)))
            omega_c = torch.where(torch.isfinite(t(law.omega_c)), t(law.omega_c), rule)
            gains = scheduled_gains(m, phi, trans, G[:, :, 0], omega_c, t(law.zeta_c))
        else:
            omega_c = torch.full_like(rigid["J"], torch.nan)
            gains = t(law.gains)
        Ky = t(law.gain_scale)[:, None] * gains
        return LoopParts(G, S_q, S_v, Ky, _sections(law), t(law.omega_a), t(law.zeta_a),
                         {**rigid, "omega_c": omega_c, "zeta_c": t(law.zeta_c)})


def bilinear(u: torch.Tensor, X: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """``u^T X v`` of each batch member (`batch x n`, `batch x n x n`, `batch x n`):
    `batch`. Products in a fixed order: a three-operand ``einsum`` lets opt_einsum pick
    its contraction order by iterating sets, so the round-off would follow the process's
    hash seed (a dask worker's result its own)."""
    return ((X @ v[..., None])[..., 0] * u).sum(-1)


def scheduled_gains(m: Matrices, phi: torch.Tensor, trans: torch.Tensor, b: torch.Tensor,
                    omega_c: torch.Tensor, zeta_c: torch.Tensor) -> torch.Tensor:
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
    """
    s = torch.complex(-zeta_c * omega_c, omega_c * torch.sqrt(torch.clamp(1 - zeta_c**2,
                                                                         min=0.0)))
    cplx = torch.complex128

    def pencil(u: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
        return (s * s * bilinear(u, m.M, v).to(cplx) + s * bilinear(u, m.C, v).to(cplx)
                + bilinear(u, m.K, v).to(cplx))

    a, e, c, Q = pencil(trans, trans), pencil(trans, phi), pencil(phi, trans), pencil(phi, phi)
    beta, g = (trans * b).sum(1).to(cplx), -(phi * b).sum(1).to(cplx)
    R = (c * e - a * Q) / (g * a + beta * c)
    K_d = R.imag / s.imag
    return torch.stack([R.real - K_d * s.real, K_d], dim=1)


def _sections(law: Law) -> list:
    """The filter chain and the delay as sections ``(b2, b1, b0, a1, a0)`` of
    ``(b2 s^2 + b1 s + b0) / (s^2 + a1 s + a0)`` (each `batch`)."""
    out = []
    zero, one = np.zeros_like(law.delay), np.ones_like(law.delay)
    for kind, v in law.filters:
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
    sample-major), from the coefficient table's mass per length."""
    from fem.flight.coefficients import TABLE, spatial_fields

    n, m = state.mach.shape
    b = np.asarray(state.burned, dtype=float).reshape(-1)
    fields = spatial_fields(vehicle, state.fleet)
    rhoA = TABLE.input("rhoA", fields, {"one": np.ones_like(b), "minus_b": -b},
                       np.repeat(np.arange(n), m))
    mesh = vehicle.mesh
    mass = rhoA * mesh.lengths
    return (mass * (mesh.x_nodes[:-1] + mesh.lengths / 2)).sum(1) / mass.sum(1)

