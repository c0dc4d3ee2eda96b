"""Failure probabilities by sampling a limit state in standard normal space.

Each estimate comes with its coefficient of variation and a 95 % interval
(:func:`uq.rare_events.lognormal_interval`).

- :func:`importance_sampling`: normal sampling centred at the design point, in
  batches until the coefficient of variation reaches its target or the budget ends
  (:func:`weighted_sampling`: any instrumental density with its weights).
- :func:`subset_simulation`: Au and Beck's (2001) modified Metropolis, the levels'
  conditional probabilities ``p0``, and its coefficient of variation with the
  chains' correlation; its interval from their upper bound (the levels fully
  correlated), lognormal.
- :func:`monte_carlo`: the plain estimate with its Clopper-Pearson interval.
"""

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import stats

from uq.estimators import clopper_pearson
from uq.rare_events import Estimate, LimitState, NotConverged, lognormal_interval


@dataclass(frozen=True)
class Weighted:
    """What a run of importance sampling saw.

    The estimate ``p``, its coefficient of variation ``cov``, the rows drawn ``n``, each
    row's term (`n`: its weight where it fails, else 0) and the failing rows (`k x d`).
    """

    p: float
    cov: float
    n: int
    terms: np.ndarray
    failing: np.ndarray


def terms_estimate(terms: np.ndarray) -> tuple[float, float]:
    """Importance sampling's estimate and its coefficient of variation.

    ``terms`` (`n`): each row's weight where it fails, else 0; the coefficient of
    variation is infinite where nothing failed.
    """
    p = float(terms.mean())
    sd = float(terms.std(ddof=1) / np.sqrt(terms.size))
    return p, (sd / p if p > 0 else float("inf"))


def weighted_sampling(g: LimitState, draw: Callable[[int], tuple[np.ndarray, np.ndarray]],
                      *, budget: int, cov_target: float, batch: int) -> Weighted:
    """Importance sampling's loop over batches of ``batch`` rows from ``draw(m)``.

    ``draw`` gives rows (`m x d`) and their weights (`m`); the loop stops when the
    coefficient of variation is at most ``cov_target`` (checked after each batch, from
    at least 500 rows) or ``budget`` rows are spent.
    """
    terms: list[np.ndarray] = []
    failing: list[np.ndarray] = []
    n, p, cov = 0, float("nan"), float("inf")
    while n < budget:
        m = min(batch, budget - n)
        u, weight = draw(m)
        fail = g(u) < 0
        terms.append(np.where(fail, weight, 0.0))
        failing.append(u[fail])
        n += m
        p, cov = terms_estimate(np.concatenate(terms))
        if n >= 500 and cov <= cov_target:
            break
    return Weighted(p, cov, n, np.concatenate(terms), np.concatenate(failing))


def importance_sampling(g: LimitState, center: np.ndarray, *, budget: int = 2000,
                        cov_target: float = 0.1, batch: int = 250,
                        seed: int | np.random.Generator = 0) -> Estimate:
    """Importance sampling with the density ``N(center, I)``.

    Batches of ``batch`` rows until the coefficient of variation is at most
    ``cov_target`` (checked after each batch, from at least 500 rows) or ``budget``
    rows are spent (:func:`weighted_sampling`). Weights ``phi(u) / phi(u - c) =
    exp(-u.c + |c|^2 / 2)``; the 95 % interval is :func:`lognormal_interval`'s from the
    weighted indicators' coefficient of variation.
    """
    rng = np.random.default_rng(seed)
    center = np.asarray(center, dtype=float)
    calls0 = g.calls

    def draw(m: int) -> tuple[np.ndarray, np.ndarray]:
        u = center + rng.standard_normal((m, center.size))
        return u, np.exp(-u @ center + center.dot(center) / 2)

    r = weighted_sampling(g, draw, budget=budget, cov_target=cov_target, batch=batch)
    return Estimate("is", r.p, lognormal_interval(r.p, r.cov), r.cov,
                    float(-stats.norm.ppf(r.p)) if 0 < r.p < 1 else None, center,
                    g.calls - calls0, {"samples": r.n, "failures": int((r.terms > 0).sum())})


def monte_carlo(g: LimitState, n: int, *, batch: int = 10_000,
                seed: int | np.random.Generator = 0) -> Estimate:
    """Plain Monte Carlo: ``k / n`` with its Clopper-Pearson interval."""
    rng = np.random.default_rng(seed)
    calls0, k, done = g.calls, 0, 0
    while done < n:
        m = min(batch, n - done)
        k += int((g(rng.standard_normal((m, g.dimension))) < 0).sum())
        done += m
    p = k / n
    cov = float(np.sqrt((1 - p) / (n * p))) if k else None
    return Estimate("mc", p, clopper_pearson(k, n), cov,
                    float(-stats.norm.ppf(p)) if 0 < p < 1 else None, None,
                    g.calls - calls0, {"samples": n, "failures": k})


def _correlation_factor(hits: np.ndarray, p: float) -> float:
    """Au and Beck's ``gamma``: the chains' indicator correlation (`n_chains x length`)."""
    n_chains, length = hits.shape
    n = n_chains * length
    gamma = 0.0
    centered = hits.astype(float)
    r0 = p * (1 - p)
    if r0 <= 0:
        return 0.0
    for k in range(1, length):
        r = np.mean(centered[:, : length - k] * centered[:, k:]) - p**2
        gamma += 2 * (1 - k * n_chains / n) * r / r0
    return max(gamma, 0.0)


def subset_simulation(g: LimitState, *, samples: int = 1000, p0: float = 0.1,
                      max_levels: int = 12, spread: float = 1.0,
                      seed: int | np.random.Generator = 0) -> Estimate:
    """Subset simulation with the modified (component-wise) Metropolis sampler.

    Each level keeps ``samples`` rows; the next threshold is the ``p0`` quantile of
    ``g``, and ``p0 samples`` chains of ``1 / p0`` states each (the seeds included)
    repopulate the level. Component proposals: uniform of half-width ``spread``
    around the current value. ``cov``: ``sqrt(sum_j (1 - p_j) / (N p_j) (1 +
    gamma_j))`` (the levels taken as independent, as Au and Beck do).
    """
    rng = np.random.default_rng(seed)
    d, calls0 = g.dimension, g.calls
    n_chains = round(p0 * samples)
    length = samples // max(n_chains, 1)
    if n_chains < 1 or length < 2:
        raise ValueError("subset_simulation: expected samples * p0 >= 1 and p0 <= 0.5")
    u = rng.standard_normal((samples, d))
    values = g(u)
    p, cov2, thresholds, level_covs = 1.0, 0.0, [], []
    for level in range(max_levels):
        order = np.argsort(values)
        threshold = float(values[order[n_chains - 1]])
        final = threshold <= 0  # p0 N or more samples fail: the last level
        hits = values < 0 if final else values <= threshold
        p_level = float(hits.mean()) if final else p0
        # level 0 is independent sampling; later levels are n_chains chains (chain-major)
        gamma = _correlation_factor(hits.reshape(n_chains, length), p_level) if level else 0.0
        level_cov2 = (1 - p_level) / (values.size * p_level) * (1 + gamma)
        cov2 += level_cov2
        level_covs.append(float(np.sqrt(level_cov2)))
        p *= p_level
        if final:
            failing = u[values < 0]
            break
        thresholds.append(threshold)
        if level == max_levels - 1:  # no level left to look at: no chains to populate it
            break
        current, current_values = u[order[:n_chains]].copy(), values[order[:n_chains]].copy()
        states, state_values = [current.copy()], [current_values.copy()]
        for _ in range(length - 1):
            candidate = current.copy()
            for j in range(d):  # component-wise acceptance under the standard normal
                proposal = current[:, j] + rng.uniform(-spread, spread, n_chains)
                accept = rng.uniform(size=n_chains) < np.exp(
                    0.5 * (current[:, j] ** 2 - proposal**2))
                candidate[:, j] = np.where(accept, proposal, current[:, j])
            moved = np.any(candidate != current, axis=1)
            candidate_values = current_values.copy()
            if moved.any():
                candidate_values[moved] = g(candidate[moved])
            keep = moved & (candidate_values <= threshold)  # stay inside the level
            current = np.where(keep[:, None], candidate, current)
            current_values = np.where(keep, candidate_values, current_values)
            states.append(current.copy())
            state_values.append(current_values.copy())
        u = np.stack(states, axis=1).reshape(-1, d)  # chain-major: n_chains x length
        values = np.stack(state_values, axis=1).reshape(-1)
    if not final:
        raise NotConverged(f"subset simulation: the failure domain was not reached in "
                           f"{max_levels} levels (P_f below {p0 ** max_levels:.1e})",
                           u[np.argmin(values)],
                           {"p_failure_below": p0**max_levels, "levels": max_levels,
                            "n_fe": g.calls - calls0, "samples_per_level": samples,
                            "thresholds": thresholds})
    cov = float(np.sqrt(cov2))
    bound = float(sum(level_covs))  # the levels fully correlated: Au and Beck's upper bound
    # the interval from the bound: with a few hundred samples a level, the levels'
    # correlation and the estimator's bias make the independent CoV's interval too narrow
    return Estimate("subset", float(p), lognormal_interval(float(p), bound), cov,
                    float(-stats.norm.ppf(p)) if 0 < p < 1 else None, None,
                    g.calls - calls0, {"levels": len(thresholds) + 1,
                                       "thresholds": thresholds, "samples_per_level": samples,
                                       "cov_upper_bound": bound, "_failing": failing})
