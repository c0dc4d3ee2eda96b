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
    assert s.n_below == 2 and s.shares["at_start"] == 0.25


def test_clopper_pearson_coverage_is_exact_and_two_sided():
    """Exact coverage from the binomial pmf (no simulation): for every p on a fine grid
    the true p lies below the interval with probability <= 2.5 % and above it with
    probability <= 2.5 %."""
    for n in (10, 64, 512):
        k = np.arange(n + 1)
        limits = np.array([clopper_pearson(int(i), n) for i in k])
        for p in np.linspace(0.001, 0.999, 250):
            pmf = stats.binom.pmf(k, n, p)
            assert pmf[limits[:, 0] > p].sum() <= 0.025 + 1e-12
            assert pmf[limits[:, 1] < p].sum() <= 0.025 + 1e-12


def _campaign_like(seed: int, n: int = 400):
    """Onsets with censored runs (at 2.8) and failed solves (NaN), as a campaign holds."""
    rng = np.random.default_rng(seed)
    onset = rng.normal(1.0, 0.08, n)
    censored = rng.random(n) < 0.05
    onset[censored] = 2.8
    ok = rng.random(n) > 0.04
    onset[~ok] = np.nan
    kind = np.where(censored, "", np.where(rng.random(n) < 0.9, "flutter", "divergence"))
    return onset, kind.astype(object), censored, ok


def test_summary_against_an_independent_computation():
    """Every number of the summary recomputed here with plain NumPy/SciPy: the point
    estimates exactly; the bootstrap intervals against scipy.stats.bootstrap (percentile,
    its own resampling), within a tenth of the interval's width (the Monte Carlo error
    of 2000 resamples at the 2.5 % and 97.5 % points is about 3 % of the width)."""
    onset, kind, censored, ok = _campaign_like(11)
    s = summarise(onset, kind, censored, ok, 0.9, seed=3)
    x, c = onset[ok], censored[ok]
    n = int(ok.sum())
    k = int(((x < 0.9) & ~c).sum())
    assert s.n == n and s.errors == int((~ok).sum()) and s.n_below == k
    assert s.p_failure == k / n  # failed solves are not in the denominator
    ci = stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method="exact")
    assert s.p_failure_ci == pytest.approx((ci.low, ci.high), rel=1e-10)
    observed = x[~c]
    assert s.onset_mean == pytest.approx(observed.mean(), rel=1e-14)
    assert s.onset_std == pytest.approx(observed.std(ddof=1), rel=1e-14)
    rng = np.random.default_rng(0)

    def scipy_interval(data, statistic):
        r = stats.bootstrap((data,), statistic, n_resamples=4000, method="percentile",
                            random_state=rng, vectorized=True)
        return r.confidence_interval.low, r.confidence_interval.high

    checks = [(s.onset_mean_ci, scipy_interval(observed, lambda a, axis: a.mean(axis=axis))),
              (s.onset_std_ci, scipy_interval(observed, lambda a, axis: a.std(axis=axis,
                                                                               ddof=1)))]
    for name, q in (("q05", 0.05), ("q50", 0.5), ("q95", 0.95)):
        assert s.quantiles[name]["value"] == pytest.approx(np.quantile(x, q), rel=1e-14)
        checks.append((s.quantiles[name]["ci"], scipy_interval(
            x, lambda a, axis, q=q: np.quantile(a, q, axis=axis))))
    for ours, theirs in checks:
        width = theirs[1] - theirs[0]
        assert abs(ours[0] - theirs[0]) <= 0.1 * width and abs(ours[1] - theirs[1]) <= 0.1 * width
    # the 5 % quantile lies below the median below the 95 % one (q read as 1 - q fails)
    assert s.quantiles["q05"]["value"] < s.quantiles["q50"]["value"] < s.quantiles["q95"]["value"]
    assert s.shares["flutter"] == pytest.approx(np.mean(kind[ok] == "flutter"))
    assert s.shares["censored"] == pytest.approx(np.mean(c))


def test_convergence_table_against_prefixes():
    onset, _, censored, ok = _campaign_like(12, 300)
    rows = convergence(onset, censored, ok, 0.9)
    assert [r["n"] for r in rows] == [int(ok[:m].sum()) for m in (8, 16, 32, 64, 128, 256, 300)]
    for r, m in zip(rows, (8, 16, 32, 64, 128, 256, 300), strict=True):
        keep = ok[:m]
        x, c = onset[:m][keep], censored[:m][keep]
        k = int(((x < 0.9) & ~c).sum())
        assert r["p_failure"] == k / keep.sum()
        ci = stats.binomtest(k, int(keep.sum())).proportion_ci(method="exact")
        assert r["p_failure_ci"] == pytest.approx([ci.low, ci.high], rel=1e-10)
        assert r["onset_mean"] == pytest.approx(x[~c].mean(), rel=1e-14)


def test_shares_are_of_the_solved_runs_only():
    """Every share's denominator is the runs that solved: failed solves (``ok`` False,
    some of them flagged at the start by whatever they held) count in none of them."""
    onset, kind, censored, ok = _campaign_like(12)
    at_start = np.random.default_rng(5).random(onset.size) < 0.1
    s = summarise(onset, kind, censored, ok, 0.9, at_start=at_start, resamples=20)
    assert (~ok).sum() > 5 and (at_start & ~ok).any()
    assert s.shares["at_start"] == pytest.approx(at_start[ok].sum() / ok.sum(), rel=1e-14)
    assert s.shares["divergence"] == pytest.approx(np.sum(kind[ok] == "divergence") / ok.sum(),
                                                   rel=1e-14)
    assert s.shares["censored"] == pytest.approx(censored[ok].sum() / ok.sum(), rel=1e-14)


def test_event_probabilities_count_and_bound_each_event():
    """Each boolean event's failures, share and Clopper-Pearson interval over n runs;
    an event that never happens has the one-sided upper bound 1 - 0.025^(1/n)."""
    from uq.estimators import clopper_pearson, event_probabilities

    events = {"a": np.array([True, False, True, False]), "b": np.zeros(4, bool)}
    out = event_probabilities(events, 4)["events"]
    assert out["a"]["failures"] == 2 and out["a"]["p"] == 0.5
    assert out["a"]["ci95"] == list(clopper_pearson(2, 4))
    assert out["b"]["p"] == 0.0 and out["b"]["ci95"][1] == pytest.approx(1 - 0.025 ** 0.25)
