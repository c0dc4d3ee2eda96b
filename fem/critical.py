"""The first instability located, and the critical-parameter search of case files.

A bracket around the first unstable point is narrowed by batched bisection
(:func:`bisect`) and a secant step on the growth rate (:func:`locate`), giving a
:class:`Critical`; :func:`critical_parameter` does it on a tracked sweep of a case.
"""

from dataclasses import dataclass, field

import numpy as np

from fem.stability import (
    SIGMA_TOL,
    BatchEvaluate,
    Evaluate,
    first_unstable,
    instability_type,
    reported_mode,
)
from fem.tracking import Sweep, match_batch, track


@dataclass(frozen=True)
class Critical:
    """The first elastic instability in a parameter range.

    ``value``: where an elastic branch first goes unstable: the secant estimate inside
    the final bisection bracket; the range start with ``at_start`` (a branch unstable
    there already); the range end with ``censored`` (none in range). ``type``
    (``flutter`` or ``divergence``), ``branch`` (bending mode) and ``frequency``
    (``|omega|`` at the crossing) are ``None`` when censored.
    """

    value: float
    type: str | None
    branch: int | None
    frequency: float | None
    censored: bool
    bracket: tuple[float, float]
    at_start: bool = False

    def as_dict(self) -> dict:
        """The critical value as a JSON-ready mapping (``type``: ``None`` when censored)."""
        return {"critical": self.value, "type": self.type, "branch": self.branch,
                "frequency": self.frequency, "censored": self.censored,
                "at_start": self.at_start, "bracket": list(self.bracket)}


@dataclass
class Bracket:
    """A parameter interval of one sample: stable at ``left``, unstable at ``right``.

    ``left_values``, ``right_values``: tracked eigenvalues (`n_eig`) at the ends;
    ``elastic``: `n_eig` mask; ``mode``: bending mode numbers; ``omega1``: the sample's
    first elastic frequency at the start of its sweep.
    """

    row: int
    left: float
    right: float
    left_values: np.ndarray
    right_values: np.ndarray
    elastic: np.ndarray
    mode: np.ndarray
    omega1: float
    at_start: bool = field(default=False)

    @property
    def sigma_tol(self) -> float:
        """The growth rate above which a branch counts as unstable: ``SIGMA_TOL omega_1``."""
        return SIGMA_TOL * self.omega1


def bisect(evaluate: BatchEvaluate, brackets: list[Bracket], xtol: float) -> None:
    """Halve every bracket until narrower than ``xtol`` (in place).

    All brackets' midpoints are evaluated in one batch per step, each midpoint's
    branches matched to the bracket's left end so the tracked identities carry over.
    """
    active = [b for b in brackets if not b.at_start]
    while active := [b for b in active if b.right - b.left > xtol]:
        mids = np.array([(b.left + b.right) / 2 for b in active])
        values = np.asarray(evaluate(np.array([b.row for b in active]), mids))
        order, _ = match_batch(np.stack([b.left_values for b in active]), values)
        values = np.take_along_axis(values, order, axis=1)
        for b, mid, v in zip(active, mids, values, strict=True):
            if (b.elastic & (v.real > b.sigma_tol)).any():
                b.right, b.right_values = float(mid), v
            else:
                b.left, b.left_values = float(mid), v


def critical_column(b: Bracket) -> int:
    """The column of the bracket's critical branch.

    The most unstable elastic branch at the right end (the most nearly unstable if
    none is yet): the one :func:`locate` reports and :mod:`fem.flight.search.gradient`
    differentiates.
    """
    unstable = b.elastic & (b.right_values.real > b.sigma_tol)
    cols = np.flatnonzero(unstable if unstable.any() else b.elastic)
    return int(cols[np.argmax(b.right_values.real[cols])])


def locate(b: Bracket) -> Critical:
    """The crossing in a bracket, its type, mode and frequency.

    A secant step on ``sigma - sigma_tol`` of the most unstable elastic branch at
    the right end (at the start with ``at_start``).
    """
    tol = b.sigma_tol
    col = critical_column(b)
    value = b.right_values[col]
    if b.at_start:
        where = b.left
    else:
        s0, s1 = b.left_values[col].real - tol, value.real - tol
        where = b.left + (b.right - b.left) * (-s0 / (s1 - s0)) if s1 > s0 else b.right
        where = float(np.clip(where, b.left, b.right))
    upper = b.elastic & (b.right_values.imag > 0)
    kind = instability_type(complex(value), b.omega1)
    return Critical(float(where), kind, reported_mode(b.right_values, col, b.mode, upper),
                    float(abs(value.imag)), False, (b.left, b.right), b.at_start)


def bracket_of(sweep: Sweep, row: int = 0) -> Bracket | None:
    """The bracket around a tracked sweep's first elastic instability.

    ``None`` when there is none; ``at_start`` when an elastic branch is unstable at
    the first point.
    """
    elastic = ~sweep.rigid
    point, _ = first_unstable(sweep.values.real[None], elastic[None],
                              np.array([sweep.sigma_tol]))
    j = int(point[0])
    if j < 0:
        return None
    left = max(j - 1, 0)
    return Bracket(row, float(sweep.params[left]), float(sweep.params[j]), sweep.values[left],
                   sweep.values[j], elastic, sweep.mode, sweep.omega1, at_start=j == 0)


def critical_parameter(evaluate: Evaluate, lo: float, hi: float, *, n_rigid: int,
                       n_grid: int = 41, xtol: float | None = None,
                       watch: int | None = None) -> tuple[Critical, Sweep]:
    """The first elastic instability in ``[lo, hi]``: tracked coarse sweep, then bisection.

    Parameters
    ----------
    evaluate : callable
        ``params (n_points) -> eigenvalues (n_points x n_eig)``.
    lo, hi : float
        The parameter range.
    n_rigid : int
        Rigid-body eigenvalues (4 free-free, 2 pinned-free, 0 otherwise).
    n_grid : int
        Points of the coarse sweep.
    xtol : float, optional
        Bracket width of the bisection; default ``1e-6 (hi - lo)``.
    watch : int, optional
        Track the identity of the elastic branches up to this mode number only, as
        in :func:`track`.

    Returns
    -------
    Critical
        The critical value, its type, branch and frequency (``censored`` at ``hi``
        with type ``None`` when none is found).
    Sweep
        The tracked coarse sweep.
    """
    if not (np.isfinite(lo) and np.isfinite(hi) and hi > lo):
        raise ValueError(f"range: expected A:B with A < B, got {lo}:{hi}")
    xtol = 1e-6 * (hi - lo) if xtol is None else xtol
    sweep = track(evaluate, np.linspace(lo, hi, n_grid), n_rigid=n_rigid, watch=watch)
    bracket = bracket_of(sweep)
    if bracket is None:
        return Critical(hi, None, None, None, True, (hi, hi)), sweep
    bisect(lambda rows, params: evaluate(params), [bracket], xtol)
    return locate(bracket), sweep
