"""The batched onset kernel: the elastic onset Mach of many parameter sets at once.

For every sample (spec section 4): sweep the trajectory from ``mach_min`` to
``min(mach_max, burnout)``. The onset is the lowest Mach at which an elastic branch
is unstable (``sigma > sigma_tol = 1e-6 omega_1``): the sweep start itself, flagged
``at_start``, when a branch is unstable there already; otherwise the first crossing,
located to ``tol`` Mach or better; no crossing: censored at the sweep's end.

**What the search is sure to find.** Each sample's sweep is a grid with spacing at
most ``w_min`` (default 0.01 Mach), plus the knots of a tabulated chamber pressure
profile (where a growth rate can peak). An elastic instability interval at least
``w_min`` wide, or one containing a knot, contains a grid point, and every grid point
is evaluated and tracked until the sample's first instability: no such interval is
skipped. (Narrower ones may be.)

Stages, each batched over samples:

1. one trajectory integration for all samples (:mod:`fem.flight.ascent.trajectory`);
2. a march through the grid in blocks of Mach numbers, all samples still searching
   together; eigenvalues from :class:`Solver` (the stationary modal basis with the
   truncation correction of the eigenvalues near the imaginary axis, or the full
   model), branches followed by :class:`fem.tracking.Tracker`; a sample stops
   when its elastic and rigid-body onsets are both found;
3. batched bisection of each sample's bracket (:func:`fem.critical.bisect`) with the
   same solver, then a secant step (:func:`fem.critical.locate`).

The stages live in their own modules: the solver (:mod:`fem.flight.search.solver`), the march
(:mod:`fem.flight.search.march`), the bisection (:mod:`fem.flight.search.bisection`), each branch's
own onset (:mod:`fem.flight.search.branch_onsets`) and the continuation past the sweep's end
(:mod:`fem.flight.search.beyond_end`); this module runs them and holds the result
(:class:`Onset`).

The rigid-body onset (the lowest grid Mach at which a rigid-body branch has
``sigma > 1e-3 omega_1``, far above round-off) is reported beside it.
"""

from dataclasses import dataclass, fields, replace

import numpy as np

from fem.flight.ascent.parameters import Parameters
from fem.flight.ascent.states import trajectories
from fem.flight.ascent.trajectory import (
    LIFTOFF_MESSAGE,
    PressureProfile,
    Trajectories,
    constant_pressure,
    liftoff_acceleration,
)
from fem.flight.ascent.variants import build_fleet
from fem.flight.definition.vehicle import Vehicle
from fem.flight.search.beyond_end import BEYOND_RATE, continuations
from fem.flight.search.bisection import locate_onsets
from fem.flight.search.branch_onsets import branch_onsets
from fem.flight.search.gradient import NAMES as GRADIENT_NAMES
from fem.flight.search.gradient import gradient_names, gradients_or_nan
from fem.flight.search.march import RIGID_SIGMA_TOL, WATCH, March, sweep_grid
from fem.flight.search.solver import MODES, Solver
from fem.terms import ALL_TERMS
from lvstab.errors import InputError, LvstabError

__all__ = [
    "BEYOND_RATE",
    "GRADIENT_NAMES",
    "MODES",
    "RIGID_SIGMA_TOL",
    "WATCH",
    "W_MIN",
    "Onset",
    "Solver",
    "onset_mach",
]  # the kernel's names, wherever they live

W_MIN = 0.01  # Mach: the narrowest unstable window the search is sure to find


@dataclass(frozen=True)
class Onset:
    """Per sample (`n_samples` arrays): onset Mach, type (``flutter``, ``divergence`` or
    ``None`` if censored), bending branch, frequency (rad/s), censored flag, ``at_start``
    (an elastic branch unstable at the sweep start: onset = start), ``width`` (of the
    final bracket the onset was located in: at most ``tol``; 0 at the start or
    censored), sweep end, rigid-body onset Mach and type, status (``ok`` or ``failed``)
    and message; with ``onset_mach(..., gradient=True)`` also ``gradient``:
    ``dM*/dtheta`` (`n_samples x n_inputs`, columns ``gradient_names``: the five of
    :data:`GRADIENT_NAMES`, then those of the variants; NaN where there is no crossing
    to differentiate: censored, at the start, failed).

    With ``onset_mach(..., branches=B)`` also each bending branch's own onset:
    ``branch_mach`` (`n_samples x B`, column ``k - 1`` for bending mode ``k``; the sweep
    end where the branch never goes unstable, flagged in ``branch_censored``; NaN
    where failed, or where a solve failed past the sample's onset before the branch
    was found) and, with ``gradient=True``, ``branch_gradient`` (`n_samples x B x
    n_inputs`). ``mach`` is the lowest of them whenever the lowest onset is one of the
    ``B`` branches'.

    With ``onset_mach(..., beyond=True)`` also ``beyond_mach`` of each censored sample
    (NaN otherwise): the sweep's end plus the growth rate its least stable branch lacks
    there, in Mach (:func:`beyond_end`), and with ``gradient=True`` its
    ``beyond_gradient`` (`n_samples x n_inputs`): a limit state's continuation past the
    sweep's end, equal to the end where a branch is just unstable there, so that a
    censored sample still says which way the onset lies. With ``branches`` too, each
    censored branch's own: ``branch_beyond`` (`n_samples x B`) and
    ``branch_beyond_gradient`` (`n_samples x B x n_inputs`).

    With ``onset_mach(..., keep_flights=True)`` also ``flights`` (:class:`Flights`): the
    search's kernel and trajectories, for a caller that computes more at these samples.
    """

    mach: np.ndarray
    type: np.ndarray
    branch: np.ndarray
    frequency: np.ndarray
    censored: np.ndarray
    at_start: np.ndarray
    width: np.ndarray
    end_mach: np.ndarray
    rigid_mach: np.ndarray
    rigid_type: np.ndarray
    status: np.ndarray
    message: np.ndarray
    gradient: np.ndarray | None = None
    gradient_names: tuple[str, ...] = GRADIENT_NAMES
    loop_branch: np.ndarray | None = None
    branch_mach: np.ndarray | None = None
    branch_censored: np.ndarray | None = None
    branch_gradient: np.ndarray | None = None
    beyond_mach: np.ndarray | None = None
    beyond_gradient: np.ndarray | None = None
    branch_beyond: np.ndarray | None = None
    branch_beyond_gradient: np.ndarray | None = None
    flights: "Flights | None" = None  # what the search built (for the margins)

    def as_dict(self, i: int = 0) -> dict:
        """Sample ``i`` as plain Python values (``gradient``: by parameter name, NaN
        where undefined; left out when not computed)."""
        def plain(value):
            return value.item() if isinstance(value, np.generic) else value
        out = {f.name: plain(np.asarray(getattr(self, f.name))[i]) for f in fields(self)
               if f.name not in ("gradient", "gradient_names", "loop_branch", "flights")
               and not f.name.startswith(("branch_", "beyond_"))}
        if self.beyond_mach is not None:
            out["beyond_mach"] = float(self.beyond_mach[i])
        if self.loop_branch is not None and any(b is not None for b in self.loop_branch):
            out["loop_branch"] = self.loop_branch[i]
        if self.gradient is not None:
            out["gradient"] = dict(zip(self.gradient_names, map(float, self.gradient[i]),
                                       strict=True))
        if self.branch_mach is not None:
            out["branches"] = [{"mode": k + 1, "mach": float(self.branch_mach[i, k]),
                                "censored": bool(self.branch_censored[i, k])}
                               for k in range(self.branch_mach.shape[1])]
        return out

    @property
    def has_gradient(self) -> np.ndarray:
        """Per sample: whether ``dM*/dtheta`` is defined (a located crossing)."""
        if self.gradient is None:
            return np.zeros(np.shape(self.mach), dtype=bool)
        return np.isfinite(self.gradient).all(axis=1)


@dataclass(frozen=True)
class Flights:
    """What an onset search built for its samples, for a caller that computes more at
    them (a campaign's margins): its kernel (:class:`fem.flight.search.solver.Solver`, of every
    sample of the call) and the integrated trajectories, ``(rows, Trajectories)``
    pairs with ``rows`` the samples' sorted positions."""

    solver: Solver
    groups: tuple


def onset_mach(vehicle: Vehicle, params: Parameters, *, mach_min: float = 0.05,
               mach_max: float = 2.8, w_min: float = W_MIN, tol: float = 1e-3,
               method: str = "reduced", k: int = MODES,
               profile: PressureProfile = constant_pressure, terms=ALL_TERMS,
               chunk: int = 2048, gradient: bool = False, loop: bool | None = None,
               branches: int = 0, beyond: bool = False, keep_flights: bool = False) -> Onset:
    """Elastic and rigid-body onset Mach of every sample of ``params``; of a vehicle
    with a ``control`` block the closed loop's onset (``loop=False``: the open loop's).

    A sample that cannot be computed (a parameter that is not a positive number, a
    vehicle that its ``params.variants`` make invalid, a motor that cannot lift the
    vehicle, a burnout before ``mach_min``, a solve that fails) is returned with
    ``status = "failed"`` and its reason; the others are computed as if it were not
    there. Only the call's own arguments raise (a path the vehicle has no field for).

    Parameters
    ----------
    vehicle : the vehicle (its model form decides the terms); ``params``: the
        uncertain parameters, `n_samples` each.
    mach_min, mach_max : sweep range; each sample's sweep ends at its burnout if earlier.
    w_min : the grid spacing bound, the narrowest unstable window sure to be found.
    tol : bracket width (Mach) the bisection narrows to before the secant step.
    method, k : ``reduced`` (stationary modal basis of ``k`` modes) or ``full``.
    profile : chamber pressure ratio ``p_c(M) / p_c``.
    chunk : flight states per eigen-solution batch (bounds memory).
    gradient : also ``dM*/dtheta`` of every parameter (:mod:`fem.flight.search.gradient`).
    loop : the closed loop (default: when the vehicle has a ``control`` block). The
        closed loop exempts no branch (:attr:`Solver.n_rigid`); ``loop_branch`` says
        which one goes unstable (:meth:`Solver.branch_label`).
    branches : also the onsets of bending modes ``1 .. branches`` each (at most
        :data:`WATCH`): the march goes on past the first instability to the sweep's end
        (or until each of them is found). A branch's onset is the first point at which
        one of its tracked eigenvalues goes unstable; an eigenvalue is assigned to a
        branch once, where it first goes unstable (a coalescence flutter to the lower
        of the coalesced modes, as the onset reports it).
    beyond : also ``beyond_mach`` of the censored samples (:func:`beyond_end`).
    keep_flights : also ``flights`` (:class:`Flights`: the kernel and the trajectories,
        for a caller that computes more at these samples; off by default, as they
        hold the kernel's parts).
    """
    if not (0 <= mach_min < mach_max):
        raise InputError(f"mach: expected 0 <= min < max, got {mach_min}:{mach_max}")
    if not (0 < w_min <= 0.1):
        raise InputError(f"w_min: expected a Mach step in (0, 0.1], got {w_min}")
    if not (0 <= branches <= WATCH):
        raise InputError(f"branches: expected an integer from 0 to {WATCH}, got {branches}")
    fleet, invalid = build_fleet(vehicle, params.variants, params.size)
    p, message = params.with_fleet(fleet).screened(fleet.rows("chamber_pressure"))
    message[message == ""] = invalid[message == ""]
    solver = Solver(vehicle, method, k, terms, fleet=fleet, loop=loop)
    lifts = liftoff_acceleration(vehicle, p.chamber_pressure, profile, fleet) > 0
    message[(message == "") & ~lifts] = LIFTOFF_MESSAGE
    out = _Result(p.size, gradient, gradient_names(p) if gradient else GRADIENT_NAMES,
                  branches, beyond)
    out.message[:] = message
    good = np.flatnonzero(message == "")
    kwargs = {"mach_min": mach_min, "mach_max": mach_max, "w_min": w_min, "tol": tol,
              "profile": profile, "chunk": chunk, "gradient": gradient,
              "branches": branches, "beyond": beyond}
    try:  # all samples' trajectories together (the same numbers however they are chunked)
        groups = [(good, trajectories(vehicle, p.take(good), profile=profile,
                                      max_mach=mach_max))] if good.size else []
    except LvstabError:  # one sample stops accelerating: find it, go on without it
        groups = []
        for i in good:
            try:
                groups.append((np.array([i]), trajectories(vehicle, p.take([i]),
                                                           profile=profile, max_mach=mach_max)))
            except LvstabError as exc:
                out.message[i] = str(exc).splitlines()[0][:200]
    for rows, traj in groups:
        out.fill(rows, _onsets(solver, p.take(rows), traj, **kwargs))
    onset = out.onset()
    return replace(onset, flights=Flights(solver, tuple(groups))) if keep_flights else onset


@dataclass
class _Result:
    """The arrays of an :class:`Onset` while they are filled in, failed by default."""

    n: int
    gradient: bool = False
    names: tuple[str, ...] = GRADIENT_NAMES
    branches: int = 0
    beyond: bool = False

    def __post_init__(self) -> None:
        n = self.n
        self.values = {"mach": np.full(n, np.nan), "type": np.full(n, None, dtype=object),
                       "branch": np.full(n, -1), "frequency": np.full(n, np.nan),
                       "censored": np.zeros(n, dtype=bool), "at_start": np.zeros(n, dtype=bool),
                       "width": np.zeros(n), "end_mach": np.full(n, np.nan),
                       "rigid_mach": np.full(n, np.nan),
                       "rigid_type": np.full(n, None, dtype=object),
                       "loop_branch": np.full(n, None, dtype=object)}
        self.message = np.full(n, "", dtype=object)
        if self.gradient:
            self.values["gradient"] = np.full((n, len(self.names)), np.nan)
        if self.branches:
            self.values["branch_mach"] = np.full((n, self.branches), np.nan)
            self.values["branch_censored"] = np.zeros((n, self.branches), dtype=bool)
            if self.gradient:
                self.values["branch_gradient"] = np.full(
                    (n, self.branches, len(self.names)), np.nan)
        if self.beyond:
            self.values["beyond_mach"] = np.full(n, np.nan)
            if self.gradient:
                self.values["beyond_gradient"] = np.full((n, len(self.names)), np.nan)
            if self.branches:
                self.values["branch_beyond"] = np.full((n, self.branches), np.nan)
                if self.gradient:
                    self.values["branch_beyond_gradient"] = np.full(
                        (n, self.branches, len(self.names)), np.nan)

    def fill(self, rows: np.ndarray, part: Onset) -> None:
        for name, array in self.values.items():
            array[rows] = getattr(part, name)
        self.message[rows] = part.message

    def onset(self) -> Onset:
        status = np.where(self.message == "", "ok", "failed").astype(object)
        return Onset(**self.values, status=status, message=self.message,
                     gradient_names=self.names)


def _onsets(solver: Solver, p: Parameters, traj: Trajectories, *, mach_min: float,
            mach_max: float, w_min: float, tol: float, profile: PressureProfile,
            chunk: int, gradient: bool = False, branches: int = 0,
            beyond: bool = False) -> Onset:
    """The kernel's stages 2 and 3 for samples whose trajectories are integrated."""
    end = np.minimum(mach_max, traj.burnout_mach)
    early = end <= mach_min
    grid = sweep_grid(mach_min, np.where(early, mach_max, end), w_min,
                      getattr(profile, "knots", None))
    march = March(solver, p, traj, grid, solver.n_rigid, chunk, branches, keep_end=beyond)
    for i in np.flatnonzero(early):
        march.status[i] = "failed"
        march.message[i] = (f"mach.min: the sample burns out at Mach {end[i]:.3f}, before "
                            f"the sweep's start {mach_min}")
    march.run()
    result = march.result
    brackets = [b for b in march.brackets if b is not None]
    per_branch = [(row, k, b) for row, found in enumerate(march.branch_brackets)
                  for k, b in found.items()]
    locate_onsets(march, brackets, [b for _, _, b in per_branch], tol)
    failed = march.status != "ok"
    for name, value in (("mach", np.nan), ("censored", False), ("rigid_mach", np.nan)):
        result[name][failed] = value
    slopes = branch_slopes = branch_mach = branch_censored = None
    if gradient:
        slopes = gradients_or_nan(solver, p, traj, [b for b in brackets if not failed[b.row]],
                                  result["mach"], profile=profile, max_mach=mach_max)
    if branches:
        branch_mach, branch_censored, branch_slopes = branch_onsets(
            march, per_branch, failed, branches, gradient=gradient, profile=profile,
            max_mach=mach_max)
    beyond_mach = beyond_slopes = branch_beyond = branch_beyond_slopes = None
    if beyond:
        beyond_mach, beyond_slopes, branch_beyond, branch_beyond_slopes = continuations(
            march, result["censored"], branch_censored, failed, gradient=gradient,
            profile=profile, max_mach=mach_max)
    return Onset(result["mach"], result["type"], result["branch"], result["frequency"],
                 result["censored"], result["at_start"], result["width"], end,
                 result["rigid_mach"], result["rigid_type"], march.status, march.message,
                 slopes, loop_branch=result["loop_branch"], branch_mach=branch_mach,
                 branch_censored=branch_censored, branch_gradient=branch_slopes,
                 beyond_mach=beyond_mach, beyond_gradient=beyond_slopes,
                 branch_beyond=branch_beyond, branch_beyond_gradient=branch_beyond_slopes)
