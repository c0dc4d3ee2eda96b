"""Estimators of a campaign's results: failure probability and onset statistics.

* failure probability ``P(onset < M_req)`` with the exact (Clopper-Pearson)
  binomial interval;
* mean, standard deviation and quantiles of the onset Mach with percentile
  bootstrap intervals (seeded, vectorised);
* the same estimates on growing prefixes of the samples (convergence with N).

Censored runs (no elastic onset in the sweep) count as not failed when their sweep
reached ``M_req``; the mean and standard deviation are over uncensored onsets, the
quantiles over all runs with censored ones at their censoring Mach (valid below
the uncensored share).
"""

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import stats


def clopper_pearson(k: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Exact two-sided binomial interval for ``k`` failures in ``n`` trials.

    >>> low, high = clopper_pearson(0, 100)
    >>> low, round(high, 4)
    (0.0, 0.0362)
    """
    if n <= 0:
        return (0.0, 1.0)
    alpha = 1 - level
    low = 0.0 if k == 0 else float(stats.beta.ppf(alpha / 2, k, n - k + 1))
    high = 1.0 if k == n else float(stats.beta.ppf(1 - alpha / 2, k + 1, n - k))
    return low, high


def bootstrap_interval(values: np.ndarray, statistic: Callable[..., np.ndarray], *,
                       level: float = 0.95, resamples: int = 2000,
                       seed: int = 0) -> tuple[float, float]:
    """Percentile bootstrap interval of ``statistic(x, axis=-1)`` for a 1-d sample."""
    values = np.asarray(values, dtype=float)
    if values.size < 2:
        return (float("nan"), float("nan"))
    rng = np.random.default_rng(seed)
    index = rng.integers(0, values.size, size=(resamples, values.size))
    replicates = statistic(values[index], axis=-1)
    alpha = 1 - level
    low, high = np.quantile(replicates, [alpha / 2, 1 - alpha / 2])
    return float(low), float(high)


QUANTILES = (0.05, 0.5, 0.95)


def failures(onset: np.ndarray, censored: np.ndarray, m_req: float) -> np.ndarray:
    """The failure event: an elastic onset observed below ``M_req`` (censored runs never)."""
    return ~np.asarray(censored, dtype=bool) & (np.asarray(onset, dtype=float) < m_req)


@dataclass(frozen=True)
class Summary:
    """Estimates from a campaign's runs.

    ``n``: successful solves; ``n_below``: of them, with an elastic onset below ``m_req``
    (the failure event); ``p_failure`` with its Clopper-Pearson ``p_failure_ci``; onset
    mean and standard deviation (uncensored runs) and quantiles, with percentile
    bootstrap intervals; ``shares`` of flutter, divergence, censored and at-start runs;
    ``errors``: failed solves.
    """

    n: int
    n_below: int
    m_req: float
    p_failure: float
    p_failure_ci: tuple[float, float]
    onset_mean: float
    onset_mean_ci: tuple[float, float]
    onset_std: float
    onset_std_ci: tuple[float, float]
    quantiles: dict[str, dict]
    shares: dict[str, float]
    errors: int

    def as_dict(self) -> dict:
        """The estimates as a JSON-ready mapping.

        ``failed`` is the old name of ``n_below``, kept for one version.
        """
        return {"n": self.n, "n_below": self.n_below,
                "failed": self.n_below,  # the old name of n_below, kept for one version
                "m_req": self.m_req,
                "p_failure": self.p_failure, "p_failure_ci": list(self.p_failure_ci),
                "onset_mean": self.onset_mean, "onset_mean_ci": list(self.onset_mean_ci),
                "onset_std": self.onset_std, "onset_std_ci": list(self.onset_std_ci),
                "onset_quantiles": self.quantiles, "shares": self.shares,
                "errors": self.errors}


def summarise(onset: np.ndarray, kind: np.ndarray, censored: np.ndarray, ok: np.ndarray,
              m_req: float, *, at_start: np.ndarray | None = None, seed: int = 0,
              resamples: int = 2000) -> Summary:
    """Estimates from per-sample onset results.

    Parameters
    ----------
    onset : numpy.ndarray
        Onset Mach per sample (`n_samples`); for a censored sample, its censoring Mach.
    kind : numpy.ndarray
        ``"flutter"``, ``"divergence"`` or ``""`` per sample.
    censored : numpy.ndarray
        No instability up to the end of the sweep (`n_samples` bool).
    ok : numpy.ndarray
        The solve succeeded (`n_samples` bool); the others count as ``errors``.
    m_req : float
        The Mach number the vehicle must fly through.
    at_start : numpy.ndarray, optional
        Unstable where the sweep starts (its onset is the start, below ``m_req``).
    seed, resamples : int
        The bootstrap's stream and number of resamples.

    Returns
    -------
    Summary
        Failure probability with its Clopper-Pearson interval, onset statistics with
        bootstrap intervals, instability shares.

    Examples
    --------
    >>> s = summarise([0.9, 1.1, 1.3, 2.0], ["flutter"] * 3 + [None], [False] * 3 + [True],
    ...               [True] * 4, 1.0, resamples=200)
    >>> s.n, s.n_below, s.p_failure
    (4, 1, 0.25)
    """
    onset, kind = np.asarray(onset, dtype=float), np.asarray(kind, dtype=object)
    censored, ok = np.asarray(censored, dtype=bool), np.asarray(ok, dtype=bool)
    at_start = np.zeros(onset.shape, dtype=bool) if at_start is None else np.asarray(
        at_start, dtype=bool)
    x, c, t = onset[ok], censored[ok], kind[ok]
    n = int(ok.sum())
    k = int(failures(x, c, m_req).sum())
    uncensored = x[~c]
    mean = float(uncensored.mean()) if uncensored.size else float("nan")
    std = float(uncensored.std(ddof=1)) if uncensored.size > 1 else float("nan")
    quantiles = {}
    for q in QUANTILES:
        quantiles[f"q{round(100 * q):02d}"] = {
            "value": float(np.quantile(x, q)) if n else float("nan"),
            "ci": list(bootstrap_interval(x, lambda a, axis, q=q: np.quantile(a, q, axis=axis),
                                          seed=seed, resamples=resamples))}
    shares = {name: float(np.mean(t == name)) if n else float("nan")
              for name in ("flutter", "divergence")}
    shares["censored"] = float(np.mean(c)) if n else float("nan")
    shares["at_start"] = float(np.mean(at_start[ok])) if n else float("nan")
    return Summary(
        n=n, n_below=k, m_req=m_req, p_failure=k / n if n else float("nan"),
        p_failure_ci=clopper_pearson(k, n), onset_mean=mean,
        onset_mean_ci=bootstrap_interval(uncensored, np.mean, seed=seed, resamples=resamples),
        onset_std=std,
        onset_std_ci=bootstrap_interval(uncensored, lambda a, axis: np.std(a, axis=axis, ddof=1),
                                        seed=seed, resamples=resamples),
        quantiles=quantiles, shares=shares, errors=int((~ok).sum()))


def convergence(onset: np.ndarray, censored: np.ndarray, ok: np.ndarray, m_req: float
                ) -> list[dict]:
    """Failure probability (with interval) and onset mean on prefixes N = 8, 16, ..., n."""
    onset, censored, ok = (np.asarray(a) for a in (onset, censored, ok))
    n_all = onset.size
    sizes = sorted({min(n_all, 2**e) for e in range(3, 31) if 2 ** (e - 1) < n_all} | {n_all})
    rows = []
    for size in sizes:
        keep = ok[:size]
        x, c = onset[:size][keep], censored[:size][keep]
        n = int(keep.sum())
        k = int(failures(x, c, m_req).sum())
        rows.append({"n": n, "p_failure": k / n if n else float("nan"),
                     "p_failure_ci": list(clopper_pearson(k, n)),
                     "onset_mean": float(x[~c].mean()) if (~c).any() else float("nan")})
    return rows


def event_probabilities(events: dict, n: int) -> dict:
    """Each event's failures and probability with its Clopper-Pearson 95 % interval.

    ``events``: boolean arrays over ``n`` runs, by name. Returns ``{"events": {name:
    {failures, n, p, ci95}}}``.
    """
    out = {}
    for name, failed in events.items():
        k = int(failed.sum())
        lo, hi = clopper_pearson(k, n)
        out[name] = {"failures": k, "n": n, "p": k / n if n else float("nan"),
                     "ci95": [lo, hi]}
    return {"events": out}
