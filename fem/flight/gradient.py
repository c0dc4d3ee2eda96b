"""Onset sensitivities ``dM*/dtheta`` by the implicit function theorem, batched.

At the onset ``M*`` the critical branch's growth rate meets the threshold:
``g(M, theta) = sigma(M, theta) - sigma_tol = 0``, so

    dM*/dtheta = -(dsigma/dtheta) / (dsigma/dM).

Both partial derivatives are central differences of the critical eigenvalue of the
flight state alone (no new onset search): the onset kernel's solver at ``M*`` for
the parameters moved by ``+-h`` (their trajectories integrated again, all together
in one batch) and at ``M* +- h_M``; the eigenvalues of each moved state are matched
to those at the onset (the minimum-distance assignment of
:func:`fem.stability.match_batch`), so the derivative follows the critical branch
itself. ``sigma_tol = 1e-6 omega_1`` moves with the stiffness too, by a part in
``1e6`` of ``omega_1`` (about ``1e-5`` of the growth rate's own derivative): it is
left out.

Steps: ``h = 1e-4`` of each parameter's value and ``h_M = 1e-4`` Mach. The growth
rate is smooth there (a simple eigenvalue), so the central difference's truncation
error is of order ``h^2`` (1e-8 relative); the eigenvalues' round-off (1e-13 of
``|lambda|``, about 70 rad/s) and the trajectories' integration tolerance (1e-10,
one batch for all moved samples) contribute below 1e-7 relative.

A sample without a crossing to differentiate (censored, unstable at the sweep's
start, failed) gets NaN: undefined, never 0.
"""

import numpy as np

from fem.flight.parameters import NAMES, Parameters
from fem.flight.states import trajectories
from fem.flight.trajectory import PressureProfile, Trajectories
from fem.stability import Bracket, critical_column, match_batch

REL_STEP = 1e-4  # of each parameter's value
MACH_STEP = 1e-4  # Mach


def _sigma(solver, p: Parameters, traj: Trajectories, rows: np.ndarray, mach: np.ndarray,
           reference: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """Growth rate of the branch ``cols`` of ``reference`` (`n x n_eig`) in the states of
    ``rows`` at ``mach``."""
    values = np.asarray(solver(p, traj, rows, mach))
    order, _ = match_batch(reference, values)
    values = np.take_along_axis(values, order, axis=1)
    return values[np.arange(rows.size), cols].real


def onset_gradients(solver, p: Parameters, traj: Trajectories, brackets: list[Bracket],
                    onset: np.ndarray, *, profile: PressureProfile, max_mach: float
                    ) -> np.ndarray:
    """``dM*/dtheta`` of the brackets' samples: `n_samples x len(NAMES)` (rows of the
    group ``p``; NaN where no bracket or at the start).

    ``onset`` (`n_samples`): the located onsets; ``solver``: the onset kernel's.
    """
    out = np.full((p.size, len(NAMES)), np.nan)
    crossings = [b for b in brackets if not b.at_start]
    if not crossings:
        return out
    rows = np.array([b.row for b in crossings])
    mach = onset[rows]
    cols = np.array([critical_column(b) for b in crossings])
    base = np.asarray(solver(p, traj, rows, mach))
    order, _ = match_batch(np.stack([b.right_values for b in crossings]), base)
    base = np.take_along_axis(base, order, axis=1)
    high = np.minimum(mach + MACH_STEP, traj.burnout_mach[rows])  # one-sided at burnout
    low = mach - MACH_STEP
    d_mach = (_sigma(solver, p, traj, rows, high, base, cols)
              - _sigma(solver, p, traj, rows, low, base, cols)) / (high - low)

    values = p.take(rows).as_dict()
    moved = {name: [] for name in NAMES}
    steps = []
    for name in NAMES:  # block (name, sign): every crossing once
        h = REL_STEP * values[name]
        steps.append(h)
        for sign in (1.0, -1.0):
            for other in NAMES:
                moved[other].append(values[other] + sign * h if other == name
                                    else values[other])
    fleet = None if p.fleet is None else p.fleet.take(np.tile(rows, 2 * len(NAMES)))
    q = Parameters(**{name: np.concatenate(v) for name, v in moved.items()}, fleet=fleet)
    q_traj = trajectories(solver.vehicle, q, profile=profile, max_mach=max_mach)
    n = rows.size
    at = np.minimum(np.tile(mach, 2 * len(NAMES)), q_traj.burnout_mach)
    sigma = _sigma(solver, q, q_traj, np.arange(q.size), at,
                   np.tile(base, (2 * len(NAMES), 1)), np.tile(cols, 2 * len(NAMES)))
    sigma = sigma.reshape(len(NAMES), 2, n)
    d_theta = (sigma[:, 0] - sigma[:, 1]) / (2 * np.stack(steps))  # names x n
    out[rows] = (-d_theta / d_mach).T
    return out
