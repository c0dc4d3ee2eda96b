"""Branch tracking: each eigenvalue followed from one parameter point to the next.

Branches are matched point to point by the assignment that minimises the total
distance (:func:`match_batch`, batched over samples, with a linear predictor from the
last two points; an ambiguous match refines the step), over a grid
(:func:`track`, giving a :class:`Sweep`) or step by step in a march
(:class:`Tracker`, :func:`follow`). Labels and stability: :mod:`fem.stability`.
"""

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from fem.stability import (
    AMBIGUITY,
    SIGMA_TOL,
    BatchEvaluate,
    Evaluate,
    classify,
    label_branches,
    lowest_elastic,
)


def match_batch(previous: np.ndarray, current: np.ndarray,
                watched: np.ndarray | None = None, *, scale: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray]:
    """Order each row of ``current`` to continue ``previous``: the minimum-distance assignment.

    ``current``: `n x n_eig`; entry ``j`` of a row continues ``previous[:, j]`` (a
    branch's last or predicted value).

    Returns the permutations (`n x n_eig` int) and, per row, whether any match of a
    ``watched`` branch (`n x n_eig` or `n_eig` mask; default all) was ambiguous: its
    distance more than :data:`AMBIGUITY` times that to the next-nearest candidate.
    Where every branch's nearest candidate is a different one, that is the optimal
    assignment (the sum of row minima bounds every assignment from below); the
    Hungarian algorithm settles the other rows.
    """
    n, e = current.shape
    distance = np.abs(previous[:, :, None] - current[:, None, :])
    order = distance.argmin(axis=2)
    clash = ~(np.sort(order, axis=1) == np.arange(e)).all(axis=1)
    for r in np.flatnonzero(clash):
        rows, cols = linear_sum_assignment(distance[r])
        order[r] = cols[np.argsort(rows)]
    at = (np.arange(n)[:, None], np.arange(e)[None, :], order)  # each branch's chosen entry
    chosen = distance[at]
    if e > 1:
        distance[at] = np.inf
        runner_up = distance.min(axis=2)
    else:
        runner_up = np.full((n, e), np.inf)
    scale = np.abs(previous if scale is None else scale).max(axis=1, keepdims=True) * 1e-12
    doubtful = (chosen > AMBIGUITY * runner_up) & (chosen > scale)
    if watched is not None:
        doubtful &= watched
    return order, doubtful.any(axis=1)


def match(previous: np.ndarray, current: np.ndarray,
          watched: np.ndarray | None = None) -> tuple[np.ndarray, bool]:
    """:func:`match_batch` of one branch set (`n_eig`)."""
    order, ambiguous = match_batch(previous[None], current[None],
                                   None if watched is None else watched[None])
    return order[0], bool(ambiguous[0])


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
        """The growth rate above which a branch counts as unstable: ``SIGMA_TOL omega_1``."""
        return SIGMA_TOL * self.omega1

    def unstable(self) -> np.ndarray:
        """`n_points x n_eig` mask of unstable points."""
        return self.values.real > self.sigma_tol

    def intervals(self, branch: int) -> list[tuple[float, float, str]]:
        """Grid intervals ``(start, end, type)`` where ``branch`` is unstable."""
        out: list[tuple[float, float, str]] = []
        kinds = list(classify(self.values[:, branch], self.omega1))
        start = None
        for i, kind in enumerate([*kinds, "stable"]):
            if start is not None and kind != kinds[start]:
                out.append((float(self.params[start]), float(self.params[i - 1]), kinds[start]))
                start = None
            if start is None and i < len(kinds) and kind != "stable":
                start = i
        return out


def track(evaluate: Evaluate, grid: np.ndarray, *, n_rigid: int, max_refine: int = 4,
          watch: int | None = None) -> Sweep:
    """Evaluate ``grid`` (batched) and follow every branch by continuity.

    Steps where a match of a watched branch is ambiguous are halved, up to
    ``max_refine`` times, with all new points of one level evaluated in one batch.
    Watched: the elastic branches, or with ``watch`` only the ``watch`` lowest elastic
    modes (the high-frequency ones crowd together and would
    refine the step for nothing).
    """
    params = np.asarray(grid, dtype=float)
    values = np.asarray(evaluate(params))
    rigid, mode, _ = label_branches(values[0], n_rigid)
    watched = lowest_elastic(mode, rigid, watch)
    for _ in range(max_refine):
        _, ambiguous = follow(values[0], values[1:], watched, params=params)
        bad = np.flatnonzero(ambiguous)
        if bad.size == 0:
            break
        mids = (params[bad] + params[bad + 1]) / 2
        params = np.concatenate([params, mids])
        values = np.concatenate([values, np.asarray(evaluate(mids))])
        order = np.argsort(params, kind="stable")
        params, values = params[order], values[order]
    ordered, ambiguous = follow(values[0], values[1:], watched, params=params)
    ordered = np.concatenate([values[:1], ordered])
    rigid, mode, omega1 = label_branches(ordered[0], n_rigid)
    return Sweep(params, ordered, rigid, mode, omega1, int(np.sum(ambiguous)))


class Tracker:
    """Branches of ``n`` samples followed point by point with a linear predictor.

    Each new point's eigenvalues are matched (:func:`match_batch`) to the branches'
    predicted values, ``lambda + (d lambda / d p) dp`` from the last step, so that
    branches that cross keep their identity across a coarse step (or to their last
    values, where that assignment is the closer one). With ``evaluate``, a
    step whose match of a ``watched`` branch is ambiguous is followed through
    midpoints evaluated for that sample alone, halving up to ``depth`` times.

    ``start``: `n x n_eig` values at ``start_params`` (`n`); ``watched``: `n x n_eig`.
    """

    def __init__(self, start: np.ndarray, start_params: np.ndarray,
                 watched: np.ndarray | None = None, *, evaluate: BatchEvaluate | None = None,
                 rows: np.ndarray | None = None, depth: int = 3) -> None:
        self.values = np.array(start)
        self.params = np.array(start_params, dtype=float)
        self.slope = np.zeros_like(self.values)
        self.watched = np.ones(self.values.shape, dtype=bool) if watched is None else watched
        self.evaluate, self.depth = evaluate, depth
        self.rows = np.arange(len(self.values)) if rows is None else np.asarray(rows)

    def step(self, params: np.ndarray, raw: np.ndarray, index: np.ndarray | None = None
             ) -> tuple[np.ndarray, np.ndarray]:
        """Order ``raw`` to continue the branches of the samples ``index``.

        ``raw``: `m x n_eig` at ``params`` (`m`); ``index``: `m` positions among the
        ``n`` (default all). Returns the ordered values and whether each sample's
        match was ambiguous (`m`).
        """
        index = np.arange(len(self.values)) if index is None else np.asarray(index)
        params = np.asarray(params, dtype=float)
        values, slope, last = self.values[index], self.slope[index], self.params[index]
        order, ambiguous = _predicted_match(values, values + slope * (params - last)[:, None],
                                            raw, self.watched[index])
        current = _ordered(raw, order)
        if self.evaluate is not None:
            for i in np.flatnonzero(ambiguous):
                current[i] = self._refined(int(index[i]), float(last[i]), values[i], slope[i],
                                           float(params[i]), raw[i], self.depth)
        moved = params != last
        slope[moved] = (current[moved] - values[moved]) / (params[moved] - last[moved])[:, None]
        self.values[index], self.slope[index], self.params[index] = current, slope, params
        return current, ambiguous

    def _refined(self, i: int, p0: float, v0: np.ndarray, slope: np.ndarray, p1: float,
                 raw: np.ndarray, depth: int) -> np.ndarray:
        """``raw`` (at ``p1``) ordered to continue ``v0`` (at ``p0``).

        Where the direct match is ambiguous, the match goes through the midpoint.
        """
        order, ambiguous = _predicted_match(v0[None], (v0 + slope * (p1 - p0))[None], raw[None],
                                            self.watched[i][None])
        if not ambiguous[0] or depth == 0 or p1 == p0:
            return raw[order[0]]
        mid = (p0 + p1) / 2
        raw_mid = np.asarray(self.evaluate(self.rows[i : i + 1], np.array([mid])))[0]
        v_mid = self._refined(i, p0, v0, slope, mid, raw_mid, depth - 1)
        return self._refined(i, mid, v_mid, (v_mid - v0) / (mid - p0), p1, raw, depth - 1)


def _predicted_match(last: np.ndarray, predicted: np.ndarray, raw: np.ndarray,
                     watched: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`match_batch` of ``raw`` against the predicted or the last values.

    The last values are used where that assignment is closer in total (a kink in the
    parameter path, such as a chamber pressure profile's, makes the linear predictor
    overshoot).
    """
    n = len(last)  # both matches in one call (its rows are independent; both scale by last)
    both, ambiguous = match_batch(np.concatenate([predicted, last]), np.concatenate([raw, raw]),
                                  np.concatenate([watched, watched]),
                                  scale=np.concatenate([last, last]))
    by_prediction, by_last = both[:n], both[n:]
    ambiguous_p, ambiguous_l = ambiguous[:n], ambiguous[n:]

    def cost(reference: np.ndarray, order: np.ndarray) -> np.ndarray:
        return np.abs(_ordered(raw, order) - reference).sum(axis=1)

    use_last = cost(last, by_last) < cost(predicted, by_prediction)
    order = np.where(use_last[:, None], by_last, by_prediction)
    return order, np.where(use_last, ambiguous_l, ambiguous_p)


def _ordered(raw: np.ndarray, order: np.ndarray) -> np.ndarray:
    """Each row of ``raw`` (`n x n_eig`) in its ``order`` (`n x n_eig` int)."""
    return raw[np.arange(raw.shape[0])[:, None], order]


def follow(start: np.ndarray, values: np.ndarray, watched: np.ndarray | None = None, *,
           params: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Continue the branches ``start`` through ``values``.

    ``start``: `n_eig`, at ``params[0]``; ``values``: `n_points x n_eig`, at
    ``params[1:]`` (default equally spaced). Returns the ordered values and, per
    step, whether a watched match was ambiguous (`n_points`).
    """
    params = np.arange(values.shape[0] + 1, dtype=float) if params is None else params
    tracker = Tracker(start[None], params[:1], None if watched is None else watched[None])
    ordered = np.empty_like(values)
    ambiguous = np.zeros(values.shape[0], dtype=bool)
    for j in range(values.shape[0]):
        out, amb = tracker.step(params[j + 1 : j + 2], values[j][None])
        ordered[j], ambiguous[j] = out[0], amb[0]
    return ordered, ambiguous
