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


import numpy as np
import torch

from fem.flight.definition.control_paths import control_numbers
from fem.flight.loop.law import Law, block_law, sections_of
from fem.flight.loop.parts import LoopParts, Readings
from fem.matrices import DTYPE, Matrices
from lvstab.errors import InputError

REQUIREMENTS = ("rigid_gain_db", "rigid_phase_deg", "bending_gain_db", "bending_phase_deg")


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
    return LoopParts(r.G, S_q, S_v, Ky, sections_of(law), t(law.omega_a), t(law.zeta_a),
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


def centre_of_mass(vehicle, state) -> np.ndarray:
    """Each state's centre of mass (m from the nose; `n_states`, flattened
    sample-major), from the coefficient table's mass per length (the beam's), the point
    masses and the tanks' liquid."""
    from fem.flight.ascent.coefficients import TABLE, spatial_fields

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
        from fem.flight.definition.tanks import liquid_columns

        liquid, liquid_moment = liquid_columns(vehicle, state)
        moment, total = moment + liquid_moment, total + liquid
    return moment / total

