"""Each bending branch's own onset (``onset_mach(..., branches=B)``): the march goes on
past the first instability; an eigenvalue is assigned to a branch once, where it first
goes unstable (a coalescence flutter to the lower of the coalesced modes, as the onset
reports it: :func:`record_branches`), and each branch's bracket is bisected with the
others and located like the onset (:func:`branch_onsets`).
"""

import numpy as np

from fem.critical import Bracket, locate
from fem.flight.search.gradient import gradient_names, gradients_or_nan
from fem.stability import SIGMA_TOL, coalesced


def record_branches(march, rows: np.ndarray, start: int, ordered: np.ndarray,
                     previous: np.ndarray) -> None:
    """Each tracked eigenvalue's first unstable point in ``march``'s block (a
    :class:`fem.flight.search.march.March`) at ``start``
    (``ordered``: `rows x B x n_eig`, ``previous`` the values before it): a bracket of
    the branch it is assigned to there (:func:`fem.stability.reported_mode`'s rule),
    unless that branch's onset is found already."""
    if march.assigned is None:
        march.assigned = np.zeros(march.rigid.shape, dtype=bool)
    tol = SIGMA_TOL * march.omega1[rows]
    unstable = ~march.rigid[rows][:, None, :] & (ordered.real > tol[:, None, None])
    first = np.where(unstable.any(axis=1), unstable.argmax(axis=1), -1)  # n x n_eig
    for i, row in enumerate(rows):
        rigid, mode = march.rigid[row], march.mode[row]
        fresh = np.flatnonzero((first[i] >= 0) & ~march.assigned[row])
        for c in fresh[np.argsort(first[i, fresh], kind="stable")]:
            j = int(first[i, c])
            value, left = ordered[i, j], ordered[i, j - 1] if j > 0 else previous[i]
            near = coalesced(value, int(c), ~rigid & (value.imag > 0))
            k = int(mode[near].min())
            # the branch: its eigenvalues (both of each pair), stable at the left end
            g = start + j
            mask = ~rigid & np.isin(mode, mode[near]) & ((left.real <= tol[i]) | (g == 0))
            march.assigned[row, mask | near] = True
            if k > march.branches or k in march.branch_brackets[row]:
                continue
            march.branch_brackets[row][k] = Bracket(
                int(row), float(march.grid[row, max(g - 1, 0)]), float(march.grid[row, g]),
                left, value, mask, mode, float(march.omega1[row]), at_start=g == 0)


def branch_onsets(march, per_branch: list[tuple[int, int, Bracket]],
                  failed: np.ndarray, branches: int, *, gradient: bool, **kwargs
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Each bending branch ``1 .. branches``'s own onset from its bisected bracket
    (``per_branch``: row, mode, bracket): ``branch_mach`` (`n x branches`: the sweep
    end where censored, NaN where the sample failed or a solve failed past its onset
    before the branch was found), ``branch_censored`` and, with ``gradient``, each
    branch's ``dM_k/dtheta`` (`n x branches x n_inputs`; ``kwargs`` to
    :func:`fem.flight.search.gradient.onset_gradients`)."""
    solver, p, traj = march.solver, march.p, march.trajectory
    branch_slopes = None
    branch_mach = np.repeat(march.grid[:, -1:], branches, axis=1)
    branch_censored = np.ones(branch_mach.shape, dtype=bool)
    lost = march.branches_lost[:, None] & branch_censored  # not found before the failure
    branch_mach[lost], branch_censored[lost] = np.nan, False
    for row, k, b in per_branch:
        branch_mach[row, k - 1], branch_censored[row, k - 1] = locate(b).value, False
    branch_mach[failed] = np.nan
    branch_censored[failed] = False
    if gradient:
        branch_slopes = np.full((p.size, branches, len(gradient_names(p))), np.nan)
        for k in range(1, branches + 1):
            these = [b for row, j, b in per_branch if j == k and not failed[row]]
            if these:
                branch_slopes[:, k - 1] = gradients_or_nan(
                    solver, p, traj, these, branch_mach[:, k - 1], **kwargs)
    return branch_mach, branch_censored, branch_slopes
