"""Stage 2 of the onset search: the march through each sample's Mach grid.

Each sample's grid (:func:`sweep_grid`) has spacing at most ``w_min`` plus the knots of
a tabulated chamber pressure profile; the march evaluates it in blocks of
:data:`BLOCK` Mach numbers, all samples still searching together, follows the branches
(:class:`fem.tracking.Tracker`), and notes per sample the bracket of its first elastic
instability and its rigid-body onset (with per-branch onsets also each branch's
bracket, :func:`fem.flight.search.branch_onsets.record_branches`). A sample stops when what it
looks for is found; a solve that fails marks it failed (or, past its onsets, loses only
the branches not found yet).
"""

import numpy as np

from fem.critical import Bracket
from fem.flight.ascent.parameters import Parameters
from fem.flight.ascent.trajectory import Trajectories
from fem.flight.search.branch_onsets import record_branches
from fem.flight.search.solver import Solver
from fem.stability import (
    SIGMA_TOL,
    first_unstable,
    instability_type,
    label_branches,
    lowest_elastic,
)
from fem.tracking import Tracker
from lvstab.errors import LvstabError

RIGID_SIGMA_TOL = 1e-3  # relative to omega_1: rigid-body scatter stays far below it
WATCH = 6  # elastic modes whose identity the tracking keeps (and refines steps for)
BLOCK = 12  # Mach numbers per march step


def sweep_grid(mach_min: float, end: np.ndarray, w_min: float,
               knots: np.ndarray | None = None) -> np.ndarray:
    """Each sample's Mach grid (`n_samples x n_points`): ``mach_min`` to its ``end``
    with spacing at most ``w_min``, plus the ``knots`` inside, padded with the end.
    """
    n_base = int(np.ceil((float(np.max(end)) - mach_min) / w_min - 1e-9)) + 1
    knots = np.array([]) if knots is None else np.asarray(knots, dtype=float)
    rows = []
    for e in np.atleast_1d(end):
        inner = knots[(knots > mach_min) & (knots < e)]
        rows.append(np.unique(np.concatenate([np.linspace(mach_min, e, n_base), inner])))
    width = max(r.size for r in rows)
    return np.stack([np.pad(r, (0, width - r.size), mode="edge") for r in rows])


class March:
    """The march of stage 2: per sample its tracked branches, found onsets, bracket."""

    def __init__(self, solver: Solver, p: Parameters, trajectory: Trajectories,
                 grid: np.ndarray, n_rigid: int, chunk: int, branches: int = 0,
                 keep_end: bool = False):
        self.solver, self.p, self.trajectory, self.grid = solver, p, trajectory, grid
        self.n_rigid, self.chunk, self.branches = n_rigid, chunk, branches
        n = grid.shape[0]
        self.status = np.full(n, "ok", dtype=object)
        self.message = np.full(n, "", dtype=object)
        self.result = {
            "mach": grid[:, -1].copy(), "type": np.full(n, None, dtype=object),
            "branch": np.full(n, -1), "frequency": np.full(n, np.nan),
            "censored": np.ones(n, dtype=bool), "at_start": np.zeros(n, dtype=bool),
            "width": np.zeros(n),
            "rigid_mach": grid[:, -1].copy(), "rigid_type": np.full(n, None, dtype=object),
            "loop_branch": np.full(n, None, dtype=object)}
        self.brackets: list[Bracket | None] = [None] * n
        # with ``branches``: per sample, bending mode -> the bracket of its own onset,
        # and the tracked eigenvalues already assigned to a branch
        self.branch_brackets: list[dict[int, Bracket]] = [{} for _ in range(n)]
        self.assigned: np.ndarray | None = None
        # a solve that fails past the sample's own onsets: its other branches unknown,
        # the onsets found stand (the march without ``branches`` would have stopped)
        self.branches_lost = np.zeros(n, dtype=bool)
        # with ``keep_end``: each row's tracked eigenvalues at the last grid point it
        # reached (a censored row's: the sweep's end), for :func:`beyond_end`
        self.keep_end = keep_end
        self.at_end: np.ndarray | None = None

    def evaluate(self, rows: np.ndarray, mach: np.ndarray) -> np.ndarray:
        return self.solver(self.p, self.trajectory, np.asarray(rows), np.asarray(mach),
                           self.chunk)

    def _block(self, rows: np.ndarray, cols: slice) -> tuple[np.ndarray, np.ndarray]:
        """Eigenvalues of ``rows`` at grid columns ``cols``: `n x B x n_eig`; samples
        whose solve fails are marked failed and left out (returns the rows kept), or,
        when it fails past their onsets (marching on for ``branches``), keep those and
        lose the branches not found yet.
        """
        mach = self.grid[rows, cols]
        try:
            values = self.evaluate(np.repeat(rows, mach.shape[1]), mach.reshape(-1))
            values = values.reshape(rows.size, mach.shape[1], -1)
            if np.all(np.isfinite(values)):
                return rows, values
        except LvstabError:
            pass
        kept, out = [], []
        for i, row in enumerate(rows):  # one at a time: record the failures, go on
            try:
                v = self.evaluate(np.full(mach.shape[1], row), mach[i])
                if not np.all(np.isfinite(v)):
                    raise LvstabError("non-finite eigenvalues")
            except (LvstabError, RuntimeError, ValueError) as exc:
                if self._onsets_found(row):
                    self.branches_lost[row] = True
                else:
                    self.status[row] = "failed"
                    self.message[row] = str(exc).splitlines()[0][:200]
                continue
            kept.append(row)
            out.append(v)
        if not kept:
            return np.array([], dtype=int), np.zeros((0, mach.shape[1], 1), dtype=complex)
        return np.array(kept), np.stack(out)

    def run(self) -> None:
        n, n_points = self.grid.shape
        active = np.flatnonzero(self.status == "ok")
        tracker = None
        for start in range(0, n_points, BLOCK):
            if active.size == 0:
                break
            cols = slice(start, min(n_points, start + BLOCK))
            active, values = self._block(active, cols)
            if active.size == 0:
                break
            if tracker is None:  # the first block: label the branches at the sweep start
                first = np.zeros((n, values.shape[2]), dtype=complex)
                first[active] = values[:, 0]
                self.first = first  # each branch's value at the start, in tracked order
                self.rigid = np.zeros(first.shape, dtype=bool)
                self.mode = np.zeros(first.shape, dtype=int)
                self.omega1 = np.ones(n)
                for row in active:
                    self.rigid[row], self.mode[row], self.omega1[row] = label_branches(
                        first[row], self.n_rigid)
                if self.solver.loop is not None:  # sigma_tol: the structure's omega_1
                    self.omega1[:] = self.solver.vehicle.omega1
                tracker = Tracker(first, self.grid[:, 0], lowest_elastic(self.mode, self.rigid,
                                                                          WATCH),
                                  evaluate=self.evaluate, rows=np.arange(n))
            previous = tracker.values[active].copy()
            ordered = np.empty_like(values)
            for j in range(values.shape[1]):
                ordered[:, j], _ = tracker.step(self.grid[active, start + j], values[:, j],
                                                active)
            self._record(active, start, ordered, previous)
            if self.keep_end:
                if self.at_end is None:
                    self.at_end = np.zeros((n, ordered.shape[2]), dtype=complex)
                self.at_end[active] = ordered[:, -1]
            active = np.array([r for r in active if self._searching(r)], dtype=int)

    def _onsets_found(self, row: int) -> bool:
        """Whether the row's elastic (and rigid-body) onsets are found: all that the
        march without ``branches`` looks for."""
        return self.brackets[row] is not None and (
            self.n_rigid == 0 or self.result["rigid_type"][row] is not None)

    def _searching(self, row: int) -> bool:
        if self.status[row] != "ok" or self.branches_lost[row]:
            return False
        return (not self._onsets_found(row)
                or len(self.branch_brackets[row]) < self.branches)

    def _record(self, rows: np.ndarray, start: int, ordered: np.ndarray,
                previous: np.ndarray) -> None:
        """Note each row's first elastic and rigid-body instabilities in this block."""
        rigid, mode, omega1 = self.rigid[rows], self.mode[rows], self.omega1[rows]
        sigma = ordered.real
        point, _ = first_unstable(sigma, ~rigid, SIGMA_TOL * omega1)
        rigid_point, rigid_branch = first_unstable(sigma, rigid, RIGID_SIGMA_TOL * omega1)
        for i, row in enumerate(rows):
            if self.result["rigid_type"][row] is None and rigid_point[i] >= 0:
                j = int(rigid_point[i])
                value = ordered[i, j, rigid_branch[i]]
                self.result["rigid_mach"][row] = self.grid[row, start + j]
                self.result["rigid_type"][row] = instability_type(complex(value), omega1[i])
            if self.brackets[row] is None and point[i] >= 0:
                j = int(point[i])
                g = start + j
                left = ordered[i, j - 1] if j > 0 else previous[i]
                self.brackets[row] = Bracket(
                    int(row), float(self.grid[row, max(g - 1, 0)]), float(self.grid[row, g]),
                    left, ordered[i, j], ~rigid[i], mode[i], float(omega1[i]), at_start=g == 0)
        if self.branches:
            record_branches(self, rows, start, ordered, previous)
