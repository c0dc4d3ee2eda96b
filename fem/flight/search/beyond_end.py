"""A censored onset continued past the sweep's end (``onset_mach(..., beyond=True)``):
the growth rate its least stable branch lacks at the end, counted in Mach at a fixed
rate (:data:`BEYOND_RATE`), so that a limit state still says which way the onset lies
when the vehicle is stable over the whole sweep.
"""

import numpy as np

from fem.critical import Bracket
from fem.flight.search.gradient import gradients_or_nan
from fem.flight.search.march import RIGID_SIGMA_TOL, March
from fem.stability import SIGMA_TOL

BEYOND_RATE = 0.02  # of the vehicle's omega_1, per Mach: a censored onset's continuation
# counts a growth-rate deficit of 2 % of omega_1 (a damping ratio's worth) as one Mach


def beyond_end(march: "March", censored: np.ndarray, rate: float, mode: int | None = None
               ) -> tuple[np.ndarray, list[Bracket]]:
    """The censored samples' onset continued past the sweep's end: `n` (NaN for the
    others), and per sample continued its least stable elastic branch at the end as a
    :class:`fem.critical.Bracket` at the end (its ``elastic`` mask that branch alone,
    for :func:`fem.flight.search.gradient.onset_gradients` there with ``rate``).

    ``M_e + (sigma_tol - max_c sigma_c(M_e)) / rate``: the growth rate the least stable
    branch (of modulus above ``1e-3 omega_1``: a neutral eigenvalue is none) lacks at
    the end ``M_e`` to be unstable, counted in Mach at a fixed ``rate``
    (1/s per Mach). It is continuous in the inputs (a maximum of continuous growth rates),
    meets the end where a branch becomes unstable just there, and its gradient is
    ``-(dsigma_c/dtheta) / rate`` exactly (with ``M_e`` held: the sweep's ``mach_max``,
    or a burnout whose own derivative is left out). A slope-based extrapolation of each
    branch would blow up where a branch's slope passes zero. Only its sign matters to a
    limit state (above the end: safe); it says which way the failure region lies.
    ``mode``: that bending branch's eigenvalues only (a branch's own onset, censored).
    """
    n = march.grid.shape[0]
    out, ends = np.full(n, np.nan), []
    if march.at_end is None:  # no row was marched
        return out, ends
    for row in np.flatnonzero(censored):
        values = march.at_end[row]
        end = float(march.grid[row, -1])  # padded with the end: the last column is it
        # a neutral eigenvalue (a closed loop's free drift, |lambda| ~ 0) is no branch
        # on its way to instability: its modulus sets it apart
        moving = ~march.rigid[row] & (np.abs(values) > RIGID_SIGMA_TOL * march.omega1[row])
        if mode is not None:
            moving &= march.mode[row] == mode
        cols = np.flatnonzero(moving)
        if cols.size == 0:
            continue
        c = int(cols[np.argmax(values.real[cols])])
        out[row] = end + (SIGMA_TOL * march.omega1[row] - values.real[c]) / rate
        only = np.zeros(values.shape, dtype=bool)
        only[c] = True
        ends.append(Bracket(int(row), end, end, values, values, only, march.mode[row],
                            float(march.omega1[row])))
    return out, ends


def continuations(march: "March", censored: np.ndarray, branch_censored: np.ndarray | None,
                  failed: np.ndarray, *, gradient: bool, **kwargs) -> tuple:
    """The censored onsets continued past the sweep's end (:func:`beyond_end`) and, with
    per-branch onsets (``branch_censored``), each censored branch's own: ``beyond_mach``
    (`n`), its gradient, ``branch_beyond`` (`n x B`) and its gradients (``None`` where
    not asked for; ``kwargs`` to :func:`fem.flight.search.gradient.onset_gradients`)."""
    solver, p, traj = march.solver, march.p, march.trajectory
    branch_beyond = branch_beyond_slopes = None
    rate = BEYOND_RATE * solver.vehicle.omega1

    def continued(censored: np.ndarray, mode: int | None = None):
        values, ends = beyond_end(march, censored & ~failed, rate, mode)
        slopes = (gradients_or_nan(solver, p, traj, ends, march.grid[:, -1], rate=rate,
                                   **kwargs) if gradient else None)
        return values, slopes

    beyond_mach, beyond_slopes = continued(censored)
    if branch_censored is not None:
        parts = [continued(branch_censored[:, k - 1], k)
                 for k in range(1, branch_censored.shape[1] + 1)]
        branch_beyond = np.stack([v for v, _ in parts], axis=1)
        if gradient:
            branch_beyond_slopes = np.stack([g for _, g in parts], axis=1)
    return beyond_mach, beyond_slopes, branch_beyond, branch_beyond_slopes
