"""Onset sensitivities ``dM*/dtheta`` by the implicit function theorem, batched.

At the onset ``M*`` the critical branch's growth rate meets the threshold:
``g(M, theta) = sigma(M, theta) - sigma_tol = 0``, so

    dM*/dtheta = -(dsigma/dtheta) / (dsigma/dM).

Both partial derivatives are central differences of the critical eigenvalue of the
flight state alone (no new onset search): the onset kernel's solver at ``M*`` for
the parameters moved by ``+-h`` (their trajectories integrated again, all together
in one batch) and at ``M* +- h_M``; the eigenvalues of each moved state are matched
to those at the onset (the minimum-distance assignment of
:func:`fem.tracking.match_batch`), so the derivative follows the critical branch
itself. ``sigma_tol = 1e-6 omega_1`` moves with the stiffness too, by a part in
``1e6`` of ``omega_1`` (about ``1e-5`` of the growth rate's own derivative): it is
left out.

Steps: ``h = 1e-4`` of each parameter's value and ``h_M = 1e-4`` Mach. The growth
rate is smooth there (a simple eigenvalue), so the central difference's truncation
error is of order ``h^2`` (1e-8 relative); the eigenvalues' round-off (1e-13 of
``|lambda|``, about 70 rad/s) and the trajectories' integration tolerance (1e-10,
one batch for all moved samples) contribute below 1e-7 relative.

A sample without a crossing to differentiate (censored, unstable at the sweep's
start, failed) gets NaN: undefined, never 0. So does the trim angle
(``flight/alpha0_deg``) within a step of zero: the onset is even in the trim angle
(eq 33's cross flow as ``alpha |alpha|``) with a kink at zero, where a central
difference would report a slope of 0 that is not there.
"""

import numpy as np

from fem.critical import Bracket, critical_column
from fem.flight.ascent.parameters import NAMES, Parameters
from fem.flight.ascent.states import trajectories
from fem.flight.ascent.trajectory import PressureProfile, Trajectories
from fem.flight.ascent.variants import Variants, build_fleet
from fem.tracking import match_batch
from lvstab.errors import LvstabError

REL_STEP = 1e-4  # of each parameter's value
DIRECTION_STEP = 1e-3  # of a stiffness field coefficient (standard normal)
KINKED_AT_ZERO = ("flight/alpha0_deg",)  # paths whose onset has a kink at 0: NaN there
MACH_STEP = 1e-4  # Mach


def _sigma(solver, p: Parameters, traj: Trajectories, rows: np.ndarray, mach: np.ndarray,
           reference: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """Growth rate of the branch ``cols`` of ``reference`` (`n x n_eig`) in the states of
    ``rows`` at ``mach``."""
    values = np.asarray(solver(p, traj, rows, mach))
    order, _ = match_batch(reference, values)
    values = np.take_along_axis(values, order, axis=1)
    return values[np.arange(rows.size), cols].real


def gradient_names(p: Parameters) -> tuple[str, ...]:
    """The inputs ``dM*/dtheta`` is taken for: the five named parameters, then the
    vehicle paths and the stiffness field's directions of ``p.variants``."""
    v = p.variants
    if v is None:
        return NAMES
    return (*NAMES, *v.values, *v.directions)


def onset_gradients(solver, p: Parameters, traj: Trajectories, brackets: list[Bracket],
                    onset: np.ndarray, *, profile: PressureProfile, max_mach: float,
                    rate: float | None = None) -> np.ndarray:
    """``dM*/dtheta`` of the brackets' samples: `n_samples x len(gradient_names(p))`
    (rows of the group ``p``; NaN where no bracket or at the start).

    ``onset`` (`n_samples`): the located onsets; ``solver``: the onset kernel's. A
    vehicle path moves by ``REL_STEP`` of its value, a field direction's coefficient
    by ``DIRECTION_STEP``; their moved vehicles are built again, each in its own basis.
    ``rate``: a fixed ``dsigma/dM`` in place of the branch's own (a censored onset's
    continuation, :func:`fem.flight.search.beyond_end.beyond_end`).
    """
    names = gradient_names(p)
    out = np.full((p.size, len(names)), np.nan)
    crossings = [b for b in brackets if not b.at_start]
    if not crossings:
        return out
    rows = np.array([b.row for b in crossings])
    mach = onset[rows]
    cols = np.array([critical_column(b) for b in crossings])
    base = np.asarray(solver(p, traj, rows, mach))
    order, _ = match_batch(np.stack([b.right_values for b in crossings]), base)
    base = np.take_along_axis(base, order, axis=1)
    if rate is None:
        high = np.minimum(mach + MACH_STEP, traj.burnout_mach[rows])  # one-sided at burnout
        low = mach - MACH_STEP
        d_mach = (_sigma(solver, p, traj, rows, high, base, cols)
                  - _sigma(solver, p, traj, rows, low, base, cols)) / (high - low)
    else:
        d_mach = np.full(rows.size, float(rate))

    here = p.take(rows)
    values = here.as_dict()
    moved = {name: [] for name in NAMES}
    steps = []
    for name in names:  # block (name, sign): every crossing once
        h = REL_STEP * values[name] if name in NAMES else _step(here.variants, name, rows.size)
        steps.append(h)
        for sign in (1.0, -1.0):
            for other in NAMES:
                moved[other].append(values[other] + sign * h if other == name
                                    else values[other])
    blocks = 2 * len(names)
    if p.variants is None:
        fleet = None if p.fleet is None else p.fleet.take(np.tile(rows, blocks))
        q = Parameters(**{name: np.concatenate(v) for name, v in moved.items()}, fleet=fleet)
        q_solver = solver
    else:
        q = Parameters(**{name: np.concatenate(v) for name, v in moved.items()},
                       variants=_moved_variants(here.variants, names, steps, rows.size))
        fleet, _ = build_fleet(solver.vehicle, q.variants, q.size)  # invalid: NaN below
        q = q.with_fleet(fleet)
        q_solver = type(solver)(solver.vehicle, solver.method, solver.k, solver.terms,
                                solver.band, fleet=fleet)
    q_traj = trajectories(solver.vehicle, q, profile=profile, max_mach=max_mach)
    n = rows.size
    at = np.minimum(np.tile(mach, blocks), q_traj.burnout_mach)
    sigma = _sigma(q_solver, q, q_traj, np.arange(q.size), at,
                   np.tile(base, (blocks, 1)), np.tile(cols, blocks))
    sigma = sigma.reshape(len(names), 2, n)
    d_theta = (sigma[:, 0] - sigma[:, 1]) / (2 * np.stack(steps))  # names x n
    for j, name in enumerate(names):  # a stencil across a kink: no derivative
        if name in KINKED_AT_ZERO:
            d_theta[j, np.abs(_path_value(here.variants, name, n)) <= steps[j]] = np.nan
    out[rows] = (-d_theta / d_mach).T
    return out


def _step(variants: Variants, name: str, n: int) -> np.ndarray:
    """The central difference's step of a vehicle path (relative) or a field direction's
    coefficient: `n`."""
    if name in variants.directions:
        return np.full(n, DIRECTION_STEP)
    value = np.abs(_path_value(variants, name, n))
    return REL_STEP * np.where(value > 0, value, 1.0)


def _path_value(variants: Variants, name: str, n: int) -> np.ndarray:
    """A vehicle path's values (`n`; a shared value broadcast)."""
    return np.broadcast_to(np.asarray(variants.values[name], dtype=float), (n,))


def _moved_variants(variants: Variants, names: tuple[str, ...], steps: list, n: int
                    ) -> Variants:
    """The variants of ``n`` samples in every block ``(name, sign)`` after another, as
    in the blocks of the named parameters."""
    values = {path: [] for path in variants.values}
    logs = []
    log = variants.log_stiffness
    if log is None and variants.directions:  # directions about the file's own stiffness
        log = np.zeros((n, next(iter(variants.directions.values())).size))
    for name, h in zip(names, steps, strict=True):
        for sign in (1.0, -1.0):
            for path, v in variants.values.items():
                v = np.broadcast_to(np.asarray(v, dtype=float), (n,))
                values[path].append(v + sign * h if path == name else v)
            if log is not None:
                shift = (sign * h)[:, None] * variants.directions[name][None] \
                    if name in variants.directions else 0.0
                logs.append(log + shift)
    return Variants({k: np.concatenate(v) for k, v in values.items()}, variants.scaled,
                    None if log is None else np.concatenate(logs), variants.directions)


def gradients_or_nan(solver, p: Parameters, traj: Trajectories,
                     brackets: list[Bracket], onset: np.ndarray, **kwargs) -> np.ndarray:
    """:func:`fem.flight.search.gradient.onset_gradients`, sample by sample if the batch fails
    (a moved sample's trajectory that cannot be integrated): NaN for those that fail."""
    try:
        return onset_gradients(solver, p, traj, brackets, onset, **kwargs)
    except LvstabError:
        out = np.full((p.size, len(gradient_names(p))), np.nan)
        for b in brackets:
            try:
                out[b.row] = onset_gradients(solver, p, traj, [b], onset, **kwargs)[b.row]
            except LvstabError:
                pass  # undefined: NaN, as documented
        return out
