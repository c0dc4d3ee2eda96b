"""Small failure probabilities of a limit state: what every method shares.

Every method works on a limit state ``g(u)``: rows of independent standard normals
(`n x d`) to values (`n`), failure where ``g < 0``, evaluated a batch at a time (the
finite element limit state computes a batch of onsets at once). FORM and SORM also
use its gradient: a :class:`LimitState` with ``gradient`` returns both. The
workflows wire them to the finite element model and to the surrogate; the tests
compare them with OpenTURNS on analytic limit states.

Here: the limit state (:class:`LimitState`, one in physical units through an input
space, :func:`physical_limit_state`, and one a surrogate decides where it can,
:class:`AssistedLimitState`), the result of every method (:class:`Estimate`), a search
that does not converge (:class:`NotConverged`), and the sampling methods' 95 %
intervals (:func:`lognormal_interval`: from the estimate's coefficient of variation,
never below zero). The methods: :mod:`uq.form` (FORM and SORM, the analytical ones)
and :mod:`uq.simulation` (importance sampling, subset simulation, Monte Carlo).
"""

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from uq.model import Z95, Model
from uq.space import InputSpace

Values = Callable[[np.ndarray], np.ndarray]
ValuesAndGradient = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


class LimitState:
    """A batched limit state ``g(u)`` that counts its evaluations.

    Parameters
    ----------
    values : callable
        ``u`` (`n x d`) to ``g`` (`n`).
    dimension : int
        ``d``.
    gradient : callable, optional
        ``u`` to ``(g, dg/du)`` (`n`, `n x d`); without it FORM and SORM use forward
        differences of ``values`` (``d + 1`` evaluations per gradient).
    step : float
        The forward differences' step in ``u`` (large enough for the values' own
        precision: a float32 model needs about 1e-3).
    """

    def __init__(self, values: Values, dimension: int,
                 gradient: ValuesAndGradient | None = None, *, step: float = 1e-6) -> None:
        self._values, self._gradient, self.dimension = values, gradient, int(dimension)
        self.step = float(step)
        self.calls = 0

    def __call__(self, u: np.ndarray) -> np.ndarray:
        """``g`` at the rows of ``u`` (`n x d`): `n`."""
        u = np.atleast_2d(np.asarray(u, dtype=float))
        self.calls += u.shape[0]
        return np.asarray(self._values(u), dtype=float).reshape(u.shape[0])

    @property
    def has_gradient(self) -> bool:
        """Whether ``dg/du`` comes with ``g`` (else forward differences)."""
        return self._gradient is not None

    def difference_gradient(self, u: np.ndarray, value: float) -> np.ndarray:
        """Forward differences at one point ``u`` (`d`) whose ``g`` is known: ``d`` calls."""
        moved = u[None] + self.step * np.eye(self.dimension)
        return (self(moved) - value) / self.step

    def with_gradient(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``g`` and ``dg/du`` at the rows of ``u``."""
        step = self.step
        u = np.atleast_2d(np.asarray(u, dtype=float))
        if self._gradient is not None:
            self.calls += u.shape[0]
            g, grad = self._gradient(u)
            return np.asarray(g, dtype=float), np.asarray(grad, dtype=float)
        n, d = u.shape
        moved = np.repeat(u[:, None], d + 1, axis=1)
        moved[:, 1:] += step * np.eye(d)[None]
        g = self(moved.reshape(-1, d)).reshape(n, d + 1)
        return g[:, 0], (g[:, 1:] - g[:, :1]) / step


def physical_limit_state(space: InputSpace, values: Values,
                         gradient: ValuesAndGradient | None = None) -> LimitState:
    """A limit state given in the space's physical units, seen in standard normal space.

    ``values``: ``x`` (`n x d`, columns ``space.names``) to ``g``; ``gradient``: ``x``
    to ``(g, dg/dx)``, taken to ``dg/du`` by the Nataf transform's Jacobian
    (:meth:`uq.space.InputSpace.jacobian`).
    """
    def in_u(u: np.ndarray) -> np.ndarray:
        return values(space.from_standard_normal(u))

    def with_gradient(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        g, grad_x = gradient(space.from_standard_normal(u))
        return g, np.einsum("nij,ni->nj", space.jacobian(u), np.asarray(grad_x))

    return LimitState(in_u, space.dimension, with_gradient if gradient is not None else None)


class AssistedLimitState(LimitState):
    """``g = onset - m_req`` from a model of the onset, verified near the limit state.

    The expensive model decides every row the model's 95 % interval cannot (it
    straddles ``m_req``, or the row is outside the model's domain), so no answer rests
    on the model alone near the limit state.

    Parameters
    ----------
    model : uq.model.Model
        Predictions (``mean``, ``std``, ``out_of_domain``) for rows of ``space``'s
        values.
    space : uq.space.InputSpace
        The inputs, for the transform from standard normal space.
    m_req : float
        The threshold: failure where the onset is below it.
    verify : callable
        ``x`` (`m x d`) to the expensive model's onsets (`m`; censored: +inf or above
        ``m_req``; failed solves: NaN, counted as failures).

    ``calls`` counts the model's predictions, ``verified`` the expensive ones.
    """

    def __init__(self, model: Model, space: InputSpace, m_req: float,
                 verify: Callable[[np.ndarray], np.ndarray]) -> None:
        self.model, self.space, self.m_req, self.verify = model, space, float(m_req), verify
        self.verified = 0
        super().__init__(self._values, space.dimension)

    def _values(self, u: np.ndarray) -> np.ndarray:
        x = self.space.from_standard_normal(u)
        pred = self.model.predict(x)
        mean, std = np.asarray(pred.mean, dtype=float), np.asarray(pred.std, dtype=float)
        undecided = np.abs(mean - self.m_req) <= Z95 * std
        undecided |= np.asarray(pred.out_of_domain, dtype=bool)
        onset = mean.copy()
        if undecided.any():
            onset[undecided] = np.asarray(self.verify(x[undecided]), dtype=float)
            self.verified += int(undecided.sum())
        return np.where(np.isnan(onset), -np.inf, onset - self.m_req)


@dataclass(frozen=True)
class Estimate:
    """A failure probability and how it was made.

    ``method``; ``p_failure``; ``ci``: its 95 % interval (``None`` for FORM and SORM,
    approximations without one); ``cov``: coefficient of variation (``None`` likewise);
    ``beta``: the reliability index (FORM, SORM: the design point's; sampling methods:
    ``-Phi^-1(p_failure)``); ``design_point``: ``u*`` (`d`) or ``None``; ``calls``:
    limit-state evaluations; ``details``: method-specific numbers (keys starting with
    ``_`` hold arrays for other methods, such as failure samples, and stay out of
    :meth:`as_dict`).
    """

    method: str
    p_failure: float
    ci: tuple[float, float] | None
    cov: float | None
    beta: float | None
    design_point: np.ndarray | None
    calls: int
    details: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        """The estimate as JSON-ready values."""
        return {"method": self.method, "p_failure": self.p_failure,
                "ci": None if self.ci is None else [float(c) for c in self.ci],
                "cov": self.cov, "beta": self.beta,
                "design_point": None if self.design_point is None
                else [float(v) for v in self.design_point],
                "calls": self.calls,
                **{k: v for k, v in self.details.items() if not k.startswith("_")}}


class NotConverged(RuntimeError):
    """A method stopped without an answer.

    FORM without meeting its tolerances, subset simulation without reaching the
    failure domain; ``last`` holds its last iterate
    (its standard normal point nearest failure), ``details`` what it did reach (for
    subset simulation: ``p_failure_below``, ``levels``, ``n_fe``,
    ``samples_per_level``).
    """

    def __init__(self, message: str, last: np.ndarray, details: dict | None = None) -> None:
        super().__init__(message)
        self.last = last
        self.details = dict(details or {})


def lognormal_interval(p: float, cov: float) -> tuple[float, float]:
    """The 95 % interval of an estimate ``p`` of coefficient of variation ``cov``.

    The estimate taken as lognormal: ``p exp(+-z s) / sqrt(1 + cov^2)`` with
    ``s^2 = log(1 + cov^2)``
    (the normal interval as ``cov -> 0``, never below zero, skewed up at a large
    ``cov`` as the estimators' distributions are; no failure seen: ``(0, 1)``).
    """
    if not p > 0 or not np.isfinite(cov):
        return (0.0, 1.0)
    s = float(np.sqrt(np.log1p(cov**2)))
    median = p / np.sqrt(1 + cov**2)
    return (float(median * np.exp(-Z95 * s)), float(min(1.0, median * np.exp(Z95 * s))))


