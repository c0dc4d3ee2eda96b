"""The batched onset kernel: the elastic onset Mach of many parameter sets at once.

For every sample (spec section 4): sweep the trajectory from ``mach_min`` to
``min(mach_max, burnout)``; the onset is the lowest Mach at which an elastic branch
that is stable at the start crosses ``sigma = 0`` (``sigma_tol = 1e-6 omega_1``),
located to ``tol`` Mach or better; no crossing: censored at the sweep's end.

Stages, each batched over samples:

1. one trajectory integration for all samples (:mod:`fem.trajectory`);
2. a coarse sweep on ``n_grid`` points per sample, eigenvalues in the stationary
   modal basis (plain Galerkin, eigenvalues only), branches tracked by continuity;
3. bisection of the first bracket of every sample with the accurate solver (the
   modal basis with its truncation correction, or the full model), each midpoint
   matched to the left end of its bracket so the watched branches keep their
   identity, then a secant step on ``sigma`` inside the final bracket.

The rigid-body onset (the lowest grid Mach at which a rigid-body branch has
``sigma > 1e-3 omega_1``, far above round-off) is reported beside it.
"""

from dataclasses import dataclass, fields

import numpy as np

from fem.assembly import Properties
from fem.eigen import ReducedBasis, eigenvalues
from fem.errors import InputError, LvstabError
from fem.flight import flight_system, trajectories
from fem.parameters import Parameters
from fem.stability import OMEGA_TOL, SIGMA_TOL, label_branches, match, reported_mode
from fem.terms import ALL_TERMS
from fem.trajectory import PressureProfile, constant_pressure
from fem.vehicle import Vehicle

RIGID_SIGMA_TOL = 1e-3  # relative to omega_1: rigid-body scatter stays far below it


@dataclass(frozen=True)
class Onset:
    """Per sample (`n_samples` arrays): onset Mach, type (``flutter``, ``divergence`` or
    ``""`` if censored), bending branch, frequency (rad/s), censored flag, sweep end,
    rigid-body onset Mach and type, status (``ok`` or ``failed``) and message."""

    mach: np.ndarray
    type: np.ndarray
    branch: np.ndarray
    frequency: np.ndarray
    censored: np.ndarray
    end_mach: np.ndarray
    rigid_mach: np.ndarray
    rigid_type: np.ndarray
    status: np.ndarray
    message: np.ndarray

    def as_dict(self, i: int = 0) -> dict:
        """Sample ``i`` as plain Python values."""
        def plain(value):
            return value.item() if isinstance(value, np.generic) else value
        return {f.name: plain(np.asarray(getattr(self, f.name))[i]) for f in fields(self)}


class Solver:
    """Eigenvalues of flight states: a coarse (fast) and an accurate evaluation.

    ``method="reduced"``: the first ``k`` stationary modes of the vehicle at lift-off
    (shared by every sample: scaling ``EI`` leaves the modes unchanged); coarse =
    plain Galerkin, accurate = with the modal truncation correction.
    ``method="full"``: the full model for both.
    """

    def __init__(self, vehicle: Vehicle, method: str = "reduced", k: int = 24,
                 terms=ALL_TERMS):
        if method not in ("reduced", "full"):
            raise InputError(f"method: expected reduced | full, got {method!r}")
        self.vehicle, self.method, self.terms = vehicle, method, terms
        if method == "reduced":
            self.basis = ReducedBasis.of_beam(vehicle.mesh, Properties.of_mesh(vehicle.mesh), k)

    def coarse(self, system) -> np.ndarray:
        if self.method == "full":
            return eigenvalues(system.matrices()).numpy()
        return eigenvalues(system.project(self.basis.Phi)).numpy()

    def accurate(self, system) -> np.ndarray:
        if self.method == "full":
            return eigenvalues(system.matrices()).numpy()
        return self.basis.solve(system).corrected.numpy()


def _evaluate(solver: Solver, vehicle: Vehicle, params: Parameters, trajectory, mach: np.ndarray,
              rows: np.ndarray, accurate: bool, chunk: int) -> np.ndarray:
    """Eigenvalues of samples ``rows`` at ``mach`` (`n_rows x m`): `n_rows x m x n_eig`,
    evaluated in chunks of at most ``chunk`` states."""
    m = mach.shape[1]
    per = max(1, chunk // m)
    out = []
    for start in range(0, rows.size, per):
        part = slice(start, min(rows.size, start + per))
        batch = flight_system(vehicle, params, mach[part], trajectory, rows=rows[part],
                              terms=solver.terms)
        values = solver.accurate(batch.system) if accurate else solver.coarse(batch.system)
        out.append(values.reshape(mach[part].shape[0], m, -1))
    return np.concatenate(out)


def onset_mach(vehicle: Vehicle, params: Parameters, *, mach_min: float = 0.05,
               mach_max: float = 2.8, n_grid: int = 56, tol: float = 1e-3,
               method: str = "reduced", k: int = 24,
               profile: PressureProfile = constant_pressure, terms=ALL_TERMS,
               chunk: int = 2048) -> Onset:
    """Elastic and rigid-body onset Mach of every sample of ``params``.

    Parameters
    ----------
    vehicle : the vehicle; ``params``: the uncertain parameters, `n_samples` each.
    mach_min, mach_max : sweep range; each sample's sweep ends at its burnout if earlier.
    n_grid : points of the coarse sweep of each sample.
    tol : bracket width (Mach) the bisection narrows to before the secant step.
    method, k : ``reduced`` (stationary modal basis of ``k`` modes) or ``full``.
    profile : chamber pressure ratio ``p_c(M) / p_c``.
    chunk : flight states per eigen-solution batch (bounds memory).
    """
    if not (0 <= mach_min < mach_max):
        raise InputError(f"mach: expected 0 <= min < max, got {mach_min}:{mach_max}")
    p = params.resolved(vehicle.chamber_pressure)
    n = p.size
    solver = Solver(vehicle, method, k, terms)
    traj = trajectories(vehicle, p, profile=profile, max_mach=mach_max)
    end = np.minimum(mach_max, traj.burnout_mach)
    if np.any(end <= mach_min):
        raise InputError(f"mach.min: expected below every sample's burnout Mach "
                         f"({end.min():.3f}), got {mach_min}")
    grid = mach_min + (end - mach_min)[:, None] * np.linspace(0, 1, n_grid)[None]
    omega1 = vehicle.omega1 * np.sqrt(p.stiffness_scale)

    status = np.full(n, "ok", dtype=object)
    message = np.full(n, "", dtype=object)
    try:
        values = _evaluate(solver, vehicle, p, traj, grid, np.arange(n), False, chunk)
    except LvstabError:
        values = None
    if values is None or not np.all(np.isfinite(values)):
        values = _evaluate_one_by_one(solver, vehicle, p, traj, grid, status, message, chunk)

    result = {name: np.empty(n, dtype=dt) for name, dt in
              (("mach", float), ("type", object), ("branch", int), ("frequency", float),
               ("censored", bool), ("rigid_mach", float), ("rigid_type", object))}
    brackets = []
    for i in range(n):
        if status[i] != "ok":
            for name in result:
                result[name][i] = {"mach": np.nan, "type": "", "branch": -1,
                                   "frequency": np.nan, "censored": False,
                                   "rigid_mach": np.nan, "rigid_type": ""}[name]
            continue
        brackets.append(_scan(i, grid[i], values[i], vehicle.mesh.n_rigid, result))
    pending = [b for b in brackets if b is not None]
    if pending:
        _bisect(solver, vehicle, p, traj, pending, tol, chunk, result, omega1)
    return Onset(result["mach"], result["type"], result["branch"], result["frequency"],
                 result["censored"], end, result["rigid_mach"], result["rigid_type"],
                 status, message)


def _evaluate_one_by_one(solver, vehicle, p, traj, grid, status, message, chunk):
    """Fallback when a batch fails: each sample alone, failures recorded, not raised."""
    out = None
    for i in range(grid.shape[0]):
        try:
            values = _evaluate(solver, vehicle, p, traj, grid[i : i + 1], np.array([i]),
                               False, chunk)[0]
            if not np.all(np.isfinite(values)):
                raise LvstabError("non-finite eigenvalues")
        except (LvstabError, RuntimeError, ValueError) as exc:
            status[i], message[i] = "failed", str(exc).splitlines()[0][:200]
            continue
        if out is None:
            out = np.full((grid.shape[0], *values.shape), np.nan + 0j)
        out[i] = values
    return out if out is not None else np.full((grid.shape[0], grid.shape[1], 1), np.nan + 0j)


@dataclass
class _Bracket:
    sample: int
    left: float
    right: float
    left_values: np.ndarray  # tracked, at `left`
    right_values: np.ndarray
    watched: np.ndarray  # elastic and stable at the start
    mode: np.ndarray
    omega1: float


def _scan(i: int, grid: np.ndarray, values: np.ndarray, n_rigid: int, result: dict):
    """Track one sample's coarse sweep; record the rigid onset; return its bracket."""
    ordered = np.empty_like(values)
    ordered[0] = values[0]
    rigid, mode, omega1 = label_branches(values[0], n_rigid)
    for j in range(1, grid.size):
        order, _ = match(ordered[j - 1], values[j], ~rigid)
        ordered[j] = values[j][order]
    sigma = ordered.real
    rigid_bad = (sigma[:, rigid] > RIGID_SIGMA_TOL * omega1).any(axis=1)
    if rigid_bad.any():
        j = int(np.argmax(rigid_bad))
        cols = np.flatnonzero(rigid)
        worst = cols[np.argmax(sigma[j, cols])]
        result["rigid_mach"][i] = grid[j]
        result["rigid_type"][i] = ("flutter" if abs(ordered[j, worst].imag) > OMEGA_TOL * omega1
                                   else "divergence")
    else:
        result["rigid_mach"][i], result["rigid_type"][i] = grid[-1], ""
    tol = SIGMA_TOL * omega1
    watched = ~rigid & (sigma[0] <= tol)
    hits = (sigma[:, watched] > tol).any(axis=1)
    if not hits.any():
        result["mach"][i], result["type"][i], result["branch"][i] = grid[-1], "", -1
        result["frequency"][i], result["censored"][i] = np.nan, True
        return None
    j = int(np.argmax(hits))
    # the coarse solver may misplace a crossing by a fraction of a step: widen the
    # bracket one step to the left; the accurate bisection decides
    left = max(j - 2, 0)
    return _Bracket(i, float(grid[left]), float(grid[j]), ordered[left], ordered[j], watched,
                    mode, omega1)


def _bisect(solver, vehicle, p, traj, brackets: list[_Bracket], tol: float, chunk: int,
            result: dict, omega1_all: np.ndarray) -> None:
    """Batched bisection of every bracket with the accurate solver, then a secant step."""
    def accurate_at(mach: np.ndarray, rows: np.ndarray) -> np.ndarray:
        return _evaluate(solver, vehicle, p, traj, mach[:, None], rows, True, chunk)[:, 0]

    rows = np.array([b.sample for b in brackets])
    # re-evaluate both ends accurately and re-match them to the coarse tracks
    for b, lv, rv in zip(brackets, accurate_at(np.array([b.left for b in brackets]), rows),
                         accurate_at(np.array([b.right for b in brackets]), rows), strict=True):
        b.left_values = lv[match(b.left_values, lv)[0]]
        b.right_values = rv[match(b.right_values, rv)[0]]
    active = list(brackets)
    while active:
        widths = np.array([b.right - b.left for b in active])
        active = [b for b, w in zip(active, widths, strict=True) if w > tol]
        if not active:
            break
        mids = np.array([(b.left + b.right) / 2 for b in active])
        values = accurate_at(mids, np.array([b.sample for b in active]))
        for b, mid, v in zip(active, mids, values, strict=True):
            v = v[match(b.left_values, v)[0]]
            if (v.real[b.watched] > SIGMA_TOL * b.omega1).any():
                b.right, b.right_values = float(mid), v
            else:
                b.left, b.left_values = float(mid), v
    for b in brackets:
        tol_sigma = SIGMA_TOL * b.omega1
        cols = np.flatnonzero(b.watched & (b.right_values.real > tol_sigma))
        if cols.size == 0:  # the accurate solver finds the right end stable: no crossing
            cols = np.flatnonzero(b.watched)
        col = cols[np.argmax(b.right_values.real[cols])]
        s0, s1 = b.left_values[col].real - tol_sigma, b.right_values[col].real - tol_sigma
        onset = b.left + (b.right - b.left) * (-s0 / (s1 - s0)) if s1 > s0 else b.right
        onset = float(np.clip(onset, b.left, b.right))
        value = b.right_values[col]
        i = b.sample
        result["mach"][i] = onset
        result["type"][i] = "flutter" if abs(value.imag) > OMEGA_TOL * b.omega1 else "divergence"
        upper = b.watched & (b.right_values.imag > 0)
        result["branch"][i] = reported_mode(b.right_values, col, b.mode, upper)
        result["frequency"][i] = float(abs(value.imag))
        result["censored"][i] = False


