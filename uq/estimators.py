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

from dataclasses import dataclass

import numpy as np
from scipy import stats


def clopper_pearson(k: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Exact two-sided interval for a binomial proportion ``k / n``."""
    if n <= 0:
        return (0.0, 1.0)
    alpha = 1 - level
    low = 0.0 if k == 0 else float(stats.beta.ppf(alpha / 2, k, n - k + 1))
    high = 1.0 if k == n else float(stats.beta.ppf(1 - alpha / 2, k + 1, n - k))
    return low, high


def bootstrap_interval(values: np.ndarray, statistic, *, level: float = 0.95,
                       resamples: int = 2000, seed: int = 0) -> tuple[float, float]:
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
    n: int
    failed: int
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
        return {"n": self.n, "failed": self.failed, "m_req": self.m_req,
                "p_failure": self.p_failure, "p_failure_ci": list(self.p_failure_ci),
                "onset_mean": self.onset_mean, "onset_mean_ci": list(self.onset_mean_ci),
                "onset_std": self.onset_std, "onset_std_ci": list(self.onset_std_ci),
                "onset_quantiles": self.quantiles, "shares": self.shares,
                "errors": self.errors}


def summarise(onset: np.ndarray, kind: np.ndarray, censored: np.ndarray, ok: np.ndarray,
              m_req: float, *, at_start: np.ndarray | None = None, seed: int = 0,
              resamples: int = 2000) -> Summary:
    """Estimates from per-sample ``onset`` Mach, ``kind`` (flutter/divergence/""),
    ``censored``, ``ok`` (the solve succeeded) and ``at_start`` (unstable where the
    sweep starts; its onset is the start, a failure below ``M_req``): all `n_samples`."""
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
        n=n, failed=k, m_req=m_req, p_failure=k / n if n else float("nan"),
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
