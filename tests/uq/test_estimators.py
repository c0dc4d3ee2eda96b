"""Estimator coverage on synthetic data with known answers (seeded). Tolerances are
sized to the Monte Carlo error of the coverage estimate itself."""

import numpy as np
import pytest
from scipy import stats

from uq.estimators import bootstrap_interval, clopper_pearson, convergence, summarise


def test_clopper_pearson_reference_values():
    # exact limits from the beta quantiles; k = 0 and k = n are one-sided
    low, high = clopper_pearson(5, 50)
    assert low == pytest.approx(stats.beta.ppf(0.025, 5, 46))
    assert high == pytest.approx(stats.beta.ppf(0.975, 6, 45))
    assert clopper_pearson(0, 20)[0] == 0.0
    assert clopper_pearson(0, 20)[1] == pytest.approx(1 - 0.025 ** (1 / 20))
    assert clopper_pearson(20, 20)[1] == 1.0


@pytest.mark.parametrize(("p", "n"), [(0.02, 100), (0.3, 60)])
def test_clopper_pearson_covers_at_least_nominal(p, n):
    """Exact interval: coverage >= 95 % for every p (it is conservative)."""
    rng = np.random.default_rng(1)
    trials = 4000
    k = rng.binomial(n, p, trials)
    covered = sum(lo <= p <= hi for lo, hi in (clopper_pearson(int(i), n) for i in k))
    # 4000 trials: the coverage estimate's std is ~0.0035 at 0.95; allow 3 sigma below
    assert covered / trials >= 0.95 - 3 * 0.0035


def test_bootstrap_mean_interval_covers_about_95_percent():
    rng = np.random.default_rng(2)
    trials, n = 600, 200
    data = rng.normal(1.0, 0.1, (trials, n))
    covered = 0
    for i in range(trials):
        lo, hi = bootstrap_interval(data[i], np.mean, resamples=1000, seed=i)
        covered += lo <= 1.0 <= hi
    # percentile bootstrap at n = 200 is close to nominal; the coverage estimate's
    # std over 600 trials is 0.0089: accept 0.95 +- 3.5 sigma
    assert abs(covered / trials - 0.95) < 3.5 * 0.0089


def test_summary_on_known_data():
    rng = np.random.default_rng(3)
    n = 5000
    onset = rng.normal(1.05, 0.1, n)
    censored = np.zeros(n, dtype=bool)
    censored[:100] = True
    onset[:100] = 2.8
    kind = np.where(censored, "", "flutter")
    ok = np.ones(n, dtype=bool)
    ok[-10:] = False
    s = summarise(onset, kind, censored, ok, 0.9, resamples=500)
    assert s.n == n - 10 and s.errors == 10
    true_p = stats.norm.cdf(0.9, 1.05, 0.1) * (n - 100) / n
    assert s.p_failure_ci[0] <= true_p <= s.p_failure_ci[1]
    assert s.onset_mean == pytest.approx(1.05, abs=4 * 0.1 / np.sqrt(n))
    assert s.onset_std == pytest.approx(0.1, rel=0.05)
    assert s.shares["censored"] == pytest.approx(100 / (n - 10))
    assert s.shares["flutter"] == pytest.approx(1 - 100 / (n - 10))
    rows = convergence(onset, censored, ok, 0.9)
    assert [r["n"] for r in rows][:3] == [8, 16, 32] and rows[-1]["n"] == n - 10


def test_at_start_samples_are_failures_and_counted():
    """An onset at the sweep start (mach.min < M_req) fails like any early onset."""
    onset = np.array([0.05, 1.1, 0.8, 2.8])
    censored = np.array([False, False, False, True])
    at_start = np.array([True, False, False, False])
    s = summarise(onset, np.array(["flutter", "flutter", "divergence", ""], dtype=object),
                  censored, np.ones(4, dtype=bool), 0.9, at_start=at_start, resamples=50)
    assert s.failed == 2 and s.shares["at_start"] == 0.25
