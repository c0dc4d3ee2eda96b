"""What a plant hands the loop (:class:`Readings`: force shapes, sensor rows, the rigid
motions) and the loop at a batch of states in the structure's coordinates
(:class:`LoopParts`): its weights, filter chain and actuator at points ``s``, the law
as one state space and the whole block as a :class:`fem.feedback.Feedback`.
"""

from dataclasses import dataclass, replace

import numpy as np
import torch

from fem.feedback import Feedback
from fem.matrices import DTYPE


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
        A_f, B_f, C_f, D_f = series(self.sections, batch)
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


def series(sections: list, batch: int) -> tuple[torch.Tensor, ...]:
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
