"""Time responses of the closed attitude loop from its modal form: the step response
of the sensitivity ``S(s) = 1 / (1 + L(s))``, the attitude's answer to a disturbance
added to the attitude the sensors read (CR-826 Fig. 15's ``theta_w``: ``theta /
theta_w = S``, its Eq. 64).

``S`` has the closed-loop poles ``p_k`` (the zeros of ``1 + L``) as its poles, and at a
simple one the residue ``1 / L'(p_k)``, so with ``S(inf) = 1`` (a strictly proper loop)
the step response is::

    y(t) = S(0) + sum_k exp(p_k t) / (p_k L'(p_k))

(:func:`sensitivity_step`), ``L`` the margins' own (:class:`fem.flight.loop.residues.Residues`)
and ``L'`` a central difference of it. ``y(0) = 1`` is the check that every pole was
counted.
"""

import numpy as np
import torch

from fem.feedback import closed_loop
from fem.flight.loop.residues import residues
from fem.modes import cholesky

STEP = 1e-6  # relative step of the central difference of L


def sensitivity_step(m, parts, t: np.ndarray) -> dict:
    """The step response of ``S`` at times ``t`` (s) of one state (``m``, ``parts``,
    batch 1): ``{"t", "y", "final", "peak", "peak_time", "overshoot", "y0"}``
    (``overshoot``: ``peak / final - 1``; ``y0``: the sum at ``t = 0``, 1 when complete).

    Closed-loop poles where ``1 + L`` does not vanish (an unforced, unobserved mode:
    a data book's drift) are not poles of ``S`` and are left out.
    """
    r = residues(m, parts)
    values = torch.linalg.eigvals(closed_loop(m, parts.feedback()))[0].numpy()

    def L(s: np.ndarray) -> np.ndarray:
        return r(torch.as_tensor(np.asarray(s, dtype=complex)[None]))[0].numpy()

    scale = np.abs(values).max()
    with np.errstate(divide="ignore", invalid="ignore"):
        one_plus = np.abs(1 + L(values))
        poles = values[np.isfinite(one_plus) & (one_plus < 1e-6)
                       & (np.abs(values) > 1e-12 * scale)]
        h = STEP * np.maximum(np.abs(poles), 1e-3)
        slope = (L(poles + h) - L(poles - h)) / (2 * h)
        L0 = L(np.array([1e-9j]))[0]
    final = 0.0 if not np.isfinite(L0) or abs(L0) > 1e12 else float((1 / (1 + L0)).real)
    t = np.asarray(t, dtype=float)
    terms = np.exp(np.outer(t, poles)) / (poles * slope)
    y = final + terms.sum(axis=1).real
    j = int(np.argmax(y * (np.sign(final) or 1.0)))  # the extreme on the final's side
    y0 = final + float((1 / (poles * slope)).sum().real)
    return {"t": t, "y": y, "final": final, "peak": float(y[j]), "peak_time": float(t[j]),
            "overshoot": float(y[j] / final - 1) if final else None, "y0": y0}


def command_steps(m, parts, t: np.ndarray) -> dict:
    """The attitude command's step response of the closed loop at each state (batch
    `b`): the attitude the sensor reads, ``y(t)`` (`b x len(t)`), after a unit step of
    the command at ``t = 0`` from rest; the command enters where the sensor's reading
    does (the law acts on ``theta_c - theta``), the rate gyro's path unchanged.

    The closed loop ``X' = A X + b theta_c`` (:func:`fem.feedback.closed_loop`, ``b``
    the law's column of the attitude reading with the opposite sign) is integrated
    exactly for a step (held input) on the uniform times ``t`` (from 0) by one matrix
    exponential of the augmented ``[[A, b], [0, 0]] dt`` per state (``Phi``,
    ``gamma``): ``y_i = sum_{j < i} c Phi^j gamma``. Returns ``{"t",
    "y", "final", "rise_time", "overshoot"}``: ``final`` the response at the window's
    end (a free vehicle's drift makes ``A`` singular, or nearly: no static gain to
    speak of), and the tracking measures against the command (:func:`step_measures`; a
    rise and an overshoot measured against the window's end would measure the frozen
    vehicle's slow drift): ``rise_time`` (s) from 10 % to 90 % of the
    command, ``overshoot`` the peak above it.
    """
    t = np.asarray(t, dtype=float)
    steps = np.diff(t)
    if t.size < 2 or abs(t[0]) > 0 or not np.allclose(steps, steps[0], rtol=1e-9):
        raise ValueError("t: expected uniform times from 0")
    fb = parts.feedback()
    A = closed_loop(m, fb)
    batch, size = A.shape[0], A.shape[-1]
    n = m.M.shape[-1]
    column = command_column(m, fb)
    out = torch.cat([fb.S_q[:, 0], fb.S_v[:, 0], torch.zeros(batch, size - 2 * n,
                                                             dtype=A.dtype)], dim=1)
    augmented = torch.zeros(batch, size + 1, size + 1, dtype=A.dtype)
    augmented[:, :size, :size] = A
    augmented[:, :size, size] = column
    E = torch.linalg.matrix_exp(augmented * float(steps[0]))
    Phi, gamma = E[:, :size, :size], E[:, :size, size]
    # y_i = sum_{j < i} c Phi^j gamma: the rows c Phi^j by doubling (c, c Phi, then each
    # block times Phi^(2^k)), a few large products instead of one small one per step
    rows, power = out[:, None, :], Phi
    while rows.shape[1] < t.size - 1:
        rows = torch.cat([rows, rows @ power], dim=1)
        power = power @ power
    markov = (rows[:, : t.size - 1] * gamma[:, None, :]).sum(-1)
    y = torch.cat([torch.zeros(batch, 1, dtype=A.dtype), markov.cumsum(1)], dim=1).numpy()
    return {"t": t, "y": y, "final": y[:, -1], **step_measures(t, y)}


def command_column(m, fb) -> torch.Tensor:
    """The closed loop's input column of a unit attitude command (`batch x N`, the
    state ``[q, q', z]`` of :func:`fem.feedback.closed_loop`): the command enters where
    the attitude sensor's reading does, with the opposite sign (the law acts on
    ``theta_c - theta``), through the block's direct path (the gimbal's force,
    ``-M^-1 G D e_0``) and its states (``-B e_0``)."""
    n = m.M.shape[-1]
    column = torch.zeros(m.M.shape[0], 2 * n + fb.n_z, dtype=m.M.dtype)
    GD = fb.G @ fb.D[:, :, :1]  # batch x n x 1: the force of a unit attitude reading
    column[:, n : 2 * n] = -torch.cholesky_solve(GD, cholesky(m.M))[..., 0]
    column[:, 2 * n :] = -fb.B[:, :, 0]
    return column


def step_measures(t: np.ndarray, y: np.ndarray) -> dict:
    """A unit command's step response ``y`` (`b x len(t)`) measured against the command:
    ``rise_time`` (s, `b`), from the first time ``y`` reaches 0.1 to the first it reaches
    0.9 (linear between times; ``inf`` if it never does), and ``overshoot`` (`b`),
    ``max y - 1`` (0 when the peak stays below the command; ``inf`` for a response
    that is not finite)."""
    finite = np.isfinite(y).all(axis=1)
    y = np.where(np.isfinite(y), y, -np.inf)
    rows = np.arange(y.shape[0])

    def first(level: float) -> np.ndarray:
        above = y >= level
        i = np.argmax(above, axis=1)
        lo = np.maximum(i - 1, 0)
        y0, y1 = y[rows, lo], y[rows, i]
        with np.errstate(invalid="ignore", divide="ignore"):
            frac = np.where(y1 > y0, np.clip((level - y0) / (y1 - y0), 0.0, 1.0), 1.0)
        return np.where(above[rows, i] & finite, t[lo] + frac * (t[i] - t[lo]), np.inf)

    with np.errstate(invalid="ignore"):
        rise = first(0.9) - first(0.1)
    return {"rise_time": np.where(np.isfinite(rise), rise, np.inf),
            "overshoot": np.where(finite, np.maximum(y.max(axis=1) - 1, 0.0), np.inf)}
