"""Stability classification, eigenvalue branch tracking and critical-parameter search.

Conventions (spec section 4): ``lambda = sigma + i omega``; an eigenvalue is unstable
when ``sigma > sigma_tol = 1e-6 omega_1`` (``omega_1`` the first elastic frequency at the
start of a sweep), flutter when also ``|omega| > omega_tol``, divergence otherwise. The
``2 n_rigid`` eigenvalues nearest zero at the start of a sweep are the rigid-body
branches; they are tracked but never reported as elastic instabilities.
"""

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

SIGMA_TOL = 1e-6  # relative to omega_1
OMEGA_TOL = 1e-6  # relative to omega_1: below it an unstable eigenvalue is a divergence
AMBIGUITY = 0.5  # a match is ambiguous if its distance exceeds this share of the runner-up's

Evaluate = Callable[[np.ndarray], np.ndarray]
"""Maps parameter values (`n_points`) to eigenvalues (`n_points x n_eig` complex)."""


def instability_type(value: complex, omega1: float) -> str:
    """``"stable"``, ``"flutter"`` or ``"divergence"`` of one eigenvalue."""
    if value.real <= SIGMA_TOL * omega1:
        return "stable"
    return "flutter" if abs(value.imag) > OMEGA_TOL * omega1 else "divergence"


def rigid_mask(values: np.ndarray, n_rigid: int) -> np.ndarray:
    """Boolean `n_eig` mask of the ``2 n_rigid`` eigenvalues nearest zero."""
    mask = np.zeros(values.shape[-1], dtype=bool)
    mask[np.argsort(np.abs(values), kind="stable")[: 2 * n_rigid]] = True
    return mask


def match(previous: np.ndarray, current: np.ndarray,
          watched: np.ndarray | None = None) -> tuple[np.ndarray, bool]:
    """Order ``current`` (`n_eig`) so that entry ``j`` continues ``previous[j]``.

    Returns the permutation and whether any match of a ``watched`` branch (default:
    all) was ambiguous: its distance more than :data:`AMBIGUITY` times the distance
    to the next-nearest candidate.
    """
    distance = np.abs(previous[:, None] - current[None, :])
    rows, cols = linear_sum_assignment(distance)
    order = cols[np.argsort(rows)]
    chosen = distance[np.arange(previous.size), order]
    others = distance.copy()
    others[np.arange(previous.size), order] = np.inf
    runner_up = others.min(axis=1) if previous.size > 1 else np.full(previous.size, np.inf)
    scale = np.abs(previous).max() * 1e-12
    doubtful = (chosen > AMBIGUITY * runner_up) & (chosen > scale)
    if watched is not None:
        doubtful &= watched
    return order, bool(np.any(doubtful))


@dataclass(frozen=True)
class Sweep:
    """Eigenvalue branches along a parameter sweep.

    ``params``: `n_points`; ``values``: `n_points x n_eig` complex, column ``j`` one
    continuous branch; ``rigid``: `n_eig` mask of rigid-body branches; ``mode``: `n_eig`
    int, the elastic bending mode number (1, 2, ...) a branch starts from (0: rigid);
    ``omega1``: first elastic frequency at the start.
    """

    params: np.ndarray
    values: np.ndarray
    rigid: np.ndarray
    mode: np.ndarray
    omega1: float
    ambiguous_steps: int

    @property
    def sigma_tol(self) -> float:
        return SIGMA_TOL * self.omega1

    def unstable(self) -> np.ndarray:
        """`n_points x n_eig` mask of unstable points."""
        return self.values.real > self.sigma_tol

    def intervals(self, branch: int) -> list[tuple[float, float, str]]:
        """Grid intervals ``(start, end, type)`` where ``branch`` is unstable."""
        out: list[tuple[float, float, str]] = []
        col = self.values[:, branch]
        kinds = [instability_type(v, self.omega1) for v in col]
        start = None
        for i, kind in enumerate([*kinds, "stable"]):
            if start is not None and kind != kinds[start]:
                out.append((float(self.params[start]), float(self.params[i - 1]), kinds[start]))
                start = None
            if start is None and i < len(kinds) and kind != "stable":
                start = i
        return out


def label_branches(values: np.ndarray, n_rigid: int) -> tuple[np.ndarray, np.ndarray, float]:
    """Rigid mask, bending mode number (0 for rigid) and ``omega_1`` of the eigenvalues
    (`n_eig`) at the start of a sweep: elastic pairs numbered by modulus."""
    rigid = rigid_mask(values, n_rigid)
    elastic = np.flatnonzero(~rigid)
    mode = np.zeros(values.size, dtype=int)
    ranked = elastic[np.argsort(np.abs(values[elastic]), kind="stable")]
    mode[ranked] = np.arange(ranked.size) // 2 + 1
    omega1 = float(np.abs(values[ranked[0]])) if ranked.size else 1.0
    return rigid, mode, omega1


def track(evaluate: Evaluate, grid: np.ndarray, *, n_rigid: int, max_refine: int = 4,
          watch: int | None = None) -> Sweep:
    """Evaluate ``grid`` (batched) and follow every branch by continuity.

    Steps where a match of a watched branch is ambiguous are halved, up to
    ``max_refine`` times, with all new points of one level evaluated in one batch.
    Watched: the elastic branches, or with ``watch`` only the ``watch`` of them
    nearest zero at the start (the high-frequency ones crowd together and would
    refine the step for nothing).
    """
    params = np.asarray(grid, dtype=float)
    values = np.asarray(evaluate(params))
    elastic = ~rigid_mask(values[0], n_rigid)
    if watch is not None:
        rank = np.argsort(np.argsort(np.where(elastic, np.abs(values[0]), np.inf)))
        elastic &= rank < watch
    for _ in range(max_refine):
        ordered, ambiguous = _follow(values, elastic)
        bad = np.flatnonzero(ambiguous)
        if bad.size == 0:
            break
        mids = (params[bad] + params[bad + 1]) / 2
        new = np.asarray(evaluate(mids))
        params = np.concatenate([params, mids])
        values = np.concatenate([values, new])
        order = np.argsort(params, kind="stable")
        params, values = params[order], values[order]
    ordered, ambiguous = _follow(values, elastic)
    rigid, mode, omega1 = label_branches(ordered[0], n_rigid)
    return Sweep(params, ordered, rigid, mode, omega1, int(np.sum(ambiguous)))


def _follow(values: np.ndarray, watched: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    ordered = np.empty_like(values)
    ordered[0] = values[0]
    ambiguous = np.zeros(values.shape[0] - 1, dtype=bool)
    for i in range(1, values.shape[0]):
        order, ambiguous[i - 1] = match(ordered[i - 1], values[i], watched)
        ordered[i] = values[i][order]
    return ordered, ambiguous


@dataclass(frozen=True)
class Critical:
    """Lowest parameter at which an elastic branch stable at the start goes unstable.

    ``value`` is the centre of the final bisection bracket (``censored``: the range end,
    no crossing found); ``frequency`` is ``|omega|`` of the branch at the crossing.
    """

    value: float
    type: str | None
    branch: int | None
    frequency: float | None
    censored: bool
    bracket: tuple[float, float]

    def as_dict(self) -> dict:
        return {"critical": self.value, "type": self.type, "branch": self.branch,
                "frequency": self.frequency, "censored": self.censored,
                "bracket": list(self.bracket)}


def first_crossing(sweep: Sweep) -> tuple[int, int] | None:
    """``(point, branch)`` of the first grid point where a watched branch is unstable.

    Watched: elastic branches that are stable at the start of the sweep.
    """
    unstable = sweep.unstable()
    watched = ~sweep.rigid & ~unstable[0]
    hits = unstable[:, watched]
    rows = np.flatnonzero(hits.any(axis=1))
    if rows.size == 0:
        return None
    point = int(rows[0])
    candidates = np.flatnonzero(watched)[hits[point]]
    branch = int(candidates[np.argmax(sweep.values[point, candidates].real)])
    return point, branch


COALESCENCE = 0.01  # frequency distance (relative to |lambda|) of a coalesced pair


def reported_mode(values: np.ndarray, branch: int, mode: np.ndarray,
                  watched: np.ndarray) -> int:
    """Mode number to report for the unstable ``branch`` of ``values`` (`n_eig`).

    At a coalescence flutter the two branches share one frequency, and which of them
    carries the growing eigenvalue is decided by round-off; then the lower of their
    mode numbers is reported. Coalesced: a ``watched`` branch whose ``|omega|`` is
    within :data:`COALESCENCE` of ``|lambda|`` of the unstable one.
    """
    lam = values[branch]
    near = watched & (np.abs(np.abs(values.imag) - abs(lam.imag)) <= COALESCENCE * abs(lam))
    near[branch] = True
    return int(mode[near].min())


def critical_parameter(evaluate: Evaluate, lo: float, hi: float, *, n_rigid: int,
                       n_grid: int = 41, xtol: float | None = None,
                       watch: int | None = None) -> tuple[Critical, Sweep]:
    """Critical parameter in ``[lo, hi]``: tracked coarse sweep, then bisection.

    Each bisection point is matched to the left end of the bracket, so the watched
    branches keep their identity; ``xtol`` defaults to ``1e-6 (hi - lo)``; ``watch``
    as in :func:`track`.
    """
    if not (np.isfinite(lo) and np.isfinite(hi) and hi > lo):
        raise ValueError(f"range: expected A:B with A < B, got {lo}:{hi}")
    xtol = 1e-6 * (hi - lo) if xtol is None else xtol
    sweep = track(evaluate, np.linspace(lo, hi, n_grid), n_rigid=n_rigid, watch=watch)
    found = first_crossing(sweep)
    if found is None:
        return Critical(hi, None, None, None, True, (hi, hi)), sweep
    point, branch = found
    watched = ~sweep.rigid & ~sweep.unstable()[0]
    left, right = float(sweep.params[point - 1]), float(sweep.params[point])
    left_values, right_values = sweep.values[point - 1], sweep.values[point]
    while right - left > xtol:
        mid = (left + right) / 2
        values = _reordered(evaluate, mid, left_values)
        bad = watched & (values.real > sweep.sigma_tol)
        if bad.any():
            right, right_values = mid, values
            branch = int(np.flatnonzero(bad)[np.argmax(values[bad].real)])
        else:
            left, left_values = mid, values
    right_value = right_values[branch]
    kind = instability_type(complex(right_value), sweep.omega1)
    label = reported_mode(right_values, branch, sweep.mode, watched & (right_values.imag > 0))
    return Critical((left + right) / 2, kind, label, float(abs(right_value.imag)),
                    False, (left, right)), sweep


def _reordered(evaluate: Evaluate, param: float, reference: np.ndarray) -> np.ndarray:
    values = np.asarray(evaluate(np.array([param])))[0]
    order, _ = match(reference, values)
    return values[order]
