"""The design points of a union of failure events, and the system FORM estimate.

A failure domain with more than one way to fail (a series system ``g = min_k g_k``,
the launch vehicle's several elastic branches and margins) has several design points:
one per component when the components are known (:func:`component_design_points`:
FORM on each ``g_k``), else the distinct ends of FORM searches started from spread
points (:func:`search_design_points`: merged when their directions agree).

:func:`system_form` linearises each component at its design point (the half space
``alpha_k . u >= beta_k``) and integrates their union exactly:
``P = 1 - Phi_m(beta; R)`` with ``R_kl = alpha_k . alpha_l`` (the multinormal
integral; SciPy's ``multivariate_normal.cdf``), with Ditlevsen's bounds from the
components' and pairs' probabilities beside it.
"""

from dataclasses import dataclass

import numpy as np
from scipy import stats

from uq.form import Form, form
from uq.rare_events import LimitState, NotConverged

MERGE_COSINE = 0.98  # two design points in directions closer than this are one


def component_design_points(components: list[LimitState], **form_options: object
                            ) -> list[Form | None]:
    """FORM on each component (``None`` where its search does not converge)."""
    out = []
    for g in components:
        try:
            out.append(form(g, **form_options))
        except NotConverged:
            out.append(None)
    return out


def distinct(forms: list[Form], cosine: float = MERGE_COSINE) -> list[Form]:
    """The design points in distinct directions (``alpha_i . alpha_j < cosine``).

    The nearest (smallest ``beta``) kept of each group, ordered by ``beta``.
    """
    kept: list[Form] = []
    for f in sorted(forms, key=lambda f: f.beta):
        if all(float(f.alpha @ k.alpha) < cosine for k in kept):
            kept.append(f)
    return kept


def search_design_points(g: LimitState, *, starts: int | None = None, radius: float = 2.0,
                         seed: int = 0, max_calls: int | None = None,
                         cosine: float = MERGE_COSINE, extra: np.ndarray | None = None,
                         total_calls: int | None = None) -> list[Form]:
    """The distinct design points FORM finds from the origin and from spread starts.

    ``starts`` points spread over the sphere of ``radius`` (default ``2 d``: the axes'
    both directions,
    rotated at random so that no axis is preferred) and from the rows of ``extra``
    (`m x d`, e.g. failure samples of another method); each search limited to
    ``max_calls``, and no search started once ``total_calls`` are spent. Searches that
    do not converge are dropped.
    """
    d = g.dimension
    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(rng.standard_normal((d, d)))
    directions = np.concatenate([q.T, -q.T])
    if starts is not None:
        directions = directions[:starts]
    points = [np.zeros(d), *(radius * directions)]
    if extra is not None:
        points += list(np.atleast_2d(extra))
    found, calls0 = [], g.calls
    for start in points:
        if total_calls is not None and g.calls - calls0 >= total_calls:
            break
        try:
            found.append(form(g, start=start, max_calls=max_calls))
        except NotConverged:
            continue
    return distinct([f for f in found if f.beta > 0], cosine)


@dataclass(frozen=True)
class SystemForm:
    """The union of the linearised components.

    ``p_failure`` (the multinormal integral), Ditlevsen's ``bounds``, the components'
    ``betas`` and the ``correlation`` of their directions.
    """

    p_failure: float
    bounds: tuple[float, float]
    betas: np.ndarray
    correlation: np.ndarray

    def as_dict(self) -> dict:
        """JSON-ready values."""
        return {"p_failure": self.p_failure, "bounds": list(self.bounds),
                "betas": self.betas.tolist(), "correlation": self.correlation.tolist()}


def _orthant(betas: np.ndarray, R: np.ndarray) -> float:
    """``P(Y_i > beta_i for all i)`` of standard normals of correlation ``R``.

    To a relative accuracy: small probabilities are not lost to an absolute tolerance.
    """
    if betas.size == 1:
        return float(stats.norm.sf(betas[0]))
    scale = float(stats.norm.sf(betas).min())
    shrunk = (1 - 1e-8) * R + 1e-8 * np.eye(betas.size)  # opposite directions: rho = -1
    dist = stats.multivariate_normal(mean=np.zeros(betas.size), cov=shrunk,
                                     abseps=1e-6 * scale, releps=1e-6,
                                     maxpts=200_000 * betas.size)
    return float(dist.cdf(-betas))


def system_form(forms: list[Form]) -> SystemForm:
    """``P(union of alpha_k . u >= beta_k)`` of the design points ``forms``.

    Inclusion and exclusion over the subsets' orthant probabilities (up to 8 points).
    """
    from itertools import combinations

    betas = np.array([f.beta for f in forms], dtype=float)
    alphas = np.stack([f.alpha for f in forms])
    R = np.clip(alphas @ alphas.T, -1.0, 1.0)
    np.fill_diagonal(R, 1.0)
    k = betas.size
    if k > 8:
        raise ValueError(f"system_form: expected at most 8 design points, got {k}")
    single = stats.norm.sf(betas)
    p = 0.0
    for size in range(1, k + 1):
        for subset in combinations(range(k), size):
            index = list(subset)
            p += (-1) ** (size + 1) * _orthant(betas[index], R[np.ix_(index, index)])
    order = np.argsort(-single)
    pair = np.zeros((k, k))
    for i, j in combinations(range(k), 2):
        pair[i, j] = pair[j, i] = _orthant(betas[[i, j]], R[np.ix_([i, j], [i, j])])
    lower = upper = float(single[order[0]])
    for n, i in enumerate(order[1:], start=1):
        earlier = order[:n]
        lower += max(0.0, single[i] - pair[i, earlier].sum())
        upper += single[i] - pair[i, earlier].max()
    return SystemForm(float(p), (float(lower), float(min(upper, 1.0))), betas, R)
