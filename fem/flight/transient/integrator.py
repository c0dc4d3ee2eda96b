"""The classical fourth-order Runge-Kutta rule for ``x' = A(t) x + b(t)``, `batch`
systems at once.

A step costs four products of the state matrix with a vector (the matrices at the
step's start, middle and end: :class:`fem.flight.transient.schedule.Schedule` gives
them, interpolated between the nodes where the flight's matrices were computed), so a
batch of samples over thousands of steps costs little more than their matrices. The
rule is fourth order in ``dt`` for a smooth ``A(t)``; on an undamped mode of frequency
``w`` its amplification ``|R(i w dt)| = (1 - (w dt)^6 / 72 + (w dt)^8 / 576)^(1/2)`` is
below one for ``w dt < 2 sqrt 2``, so it never creates energy there (it removes
``(w dt)^6 / 144`` of the amplitude per step). :func:`coarsest_step` refuses steps
that would not read the fastest mode kept (four steps per period at least, well
inside that bound).

On the full model, whose fastest mesh modes would need steps of microseconds, the
exponential midpoint rule takes the place of this one (:func:`exponential_step`).

Shapes: ``A`` `batch x n x n`, ``x``, ``b`` `batch x n`.
"""

import math
from collections.abc import Callable

import torch

STEPS_PER_PERIOD = 4  # at least this many steps per period of the fastest mode kept


def rk4_step(x: torch.Tensor, dt: float, A0: torch.Tensor, Ah: torch.Tensor,
             A1: torch.Tensor, b0=None, bh=None, b1=None) -> torch.Tensor:
    """One step from ``x`` with the state matrices at the step's start, half and end
    (``A0``, ``Ah``, ``A1``) and the forcing there (``b0``, ``bh``, ``b1``; None: none)."""
    def f(A, y, b):
        out = (A @ y[..., None])[..., 0]
        return out if b is None else out + b

    k1 = f(A0, x, b0)
    k2 = f(Ah, x + 0.5 * dt * k1, bh)
    k3 = f(Ah, x + 0.5 * dt * k2, bh)
    k4 = f(A1, x + dt * k3, b1)
    return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def integrate(x0: torch.Tensor, t, matrix: Callable, forcing=None,
              each: Callable | None = None, rule: str = "rk4") -> torch.Tensor:
    """The states at the times ``t`` (uniform steps; `steps + 1`), `steps + 1 x batch x
    n`, from ``x0`` at ``t[0]``: ``matrix(s)`` the state matrices at time ``s``,
    ``forcing(s)`` the forcing there (None: none), ``each(k, x)`` called with the state
    after step ``k`` (outputs read while it is at hand, progress); ``rule`` ``rk4``
    (:func:`rk4_step`) or ``exponential`` (:func:`exponential_step`, the matrices and
    forcing at each step's midpoint)."""
    if rule not in ("rk4", "exponential"):
        raise ValueError(f"rule: expected rk4 | exponential, got {rule!r}")
    force = forcing if forcing is not None else (lambda s: None)
    dt = float(t[1] - t[0])
    out = torch.empty(len(t), *x0.shape, dtype=x0.dtype)
    out[0] = x0
    x = x0
    if rule == "rk4":
        A0, b0 = matrix(float(t[0])), force(float(t[0]))
    for k in range(len(t) - 1):
        s = float(t[k])
        if rule == "exponential":
            x = exponential_step(x, dt, matrix(s + 0.5 * dt), force(s + 0.5 * dt))
        else:
            Ah, A1 = matrix(s + 0.5 * dt), matrix(s + dt)
            x = rk4_step(x, dt, A0, Ah, A1, b0, force(s + 0.5 * dt), b1 := force(s + dt))
            A0, b0 = A1, b1
        out[k + 1] = x
        if each is not None:
            each(k, x)
    return out


def exponential_step(x: torch.Tensor, dt: float, A: torch.Tensor,
                     b: torch.Tensor | None = None) -> torch.Tensor:
    """One step of the exponential midpoint rule: the state matrix ``A`` and forcing
    ``b`` held at the step's midpoint and the step integrated exactly,
    ``[[Phi, gamma], [0, 1]] = exp([[A, b], [0, 0]] dt)``, ``x <- Phi x + gamma``:
    second order for a smooth ``A(t)``, exact for a held one, and stable however stiff
    (the full model's fastest mesh modes, which the explicit rule would need steps of
    microseconds for)."""
    n = A.shape[-1]
    aug = torch.zeros(A.shape[0], n + 1, n + 1, dtype=A.dtype)
    aug[:, :n, :n] = A
    if b is not None:
        aug[:, :n, n] = b
    E = torch.linalg.matrix_exp(aug * dt)
    return (E[:, :n, :n] @ x[..., None])[..., 0] + E[:, :n, n]


def coarsest_step(A: torch.Tensor) -> float:
    """The largest step that takes :data:`STEPS_PER_PERIOD` steps per period of the
    fastest mode of the state matrices ``A`` (`batch x n x n`): ``2 pi / (STEPS |lambda|
    max)``."""
    fastest = float(torch.linalg.eigvals(A).abs().max())
    return math.inf if not fastest > 0 else 2 * math.pi / (STEPS_PER_PERIOD * fastest)
