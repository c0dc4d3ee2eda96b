"""Importance sampling over several design points and cross-entropy importance
sampling (uq.mixture), and intervals whose coverage holds (tested by repeated runs)."""

import numpy as np
import pytest
from scipy import stats

from tests.uq.test_design_points import four_branch, four_branch_components
from uq.design_points import component_design_points
from uq.mixture import Mixture, cross_entropy, kish, mixture_importance_sampling
from uq.rare_events import LimitState, lognormal_interval
from uq.simulation import importance_sampling, subset_simulation


def test_lognormal_interval_is_the_normal_one_at_small_cov_and_positive_at_large():
    p = 1e-4
    low, high = lognormal_interval(p, 0.01)
    assert low == pytest.approx(p * (1 - 1.96 * 0.01), rel=1e-3)
    assert high == pytest.approx(p * (1 + 1.96 * 0.01), rel=1e-3)
    low, high = lognormal_interval(p, 0.8)
    assert 0 < low < p < high and high - p > p - low  # skewed up, never below zero
    # centred (geometrically) on the lognormal's median p / sqrt(1 + cov^2), not on p
    assert low * high == pytest.approx(p**2 / (1 + 0.8**2), rel=1e-12)


def test_the_mixture_covers_every_design_point():
    """The four-branch system: importance sampling at one design point sees one branch
    (about a quarter of the probability: its interval excludes the truth), the mixture
    over the four sees them all (its interval holds the plain Monte Carlo reference of
    10^7 samples, tests/uq/data)."""
    from tests.uq.reliability_problems import references

    reference = references()["FourBranch"]["p"]
    g = LimitState(four_branch, 2)
    one = importance_sampling(g, np.array([3.0, 3.0]) / np.sqrt(2), budget=4000, seed=1)
    assert one.ci[1] < reference
    forms = component_design_points([LimitState(c, 2) for c in four_branch_components()])
    est = mixture_importance_sampling(g, np.stack([f.design_point for f in forms]),
                                      budget=4000, seed=2)
    assert est.ci[0] <= reference <= est.ci[1]
    assert 0 < est.details["ess"] <= est.details["samples"]


def test_cross_entropy_finds_the_branches_on_its_own():
    from tests.uq.reliability_problems import references

    reference = references()["FourBranch"]["p"]
    est = cross_entropy(LimitState(four_branch, 2), components=6, budget=4000, seed=3)
    assert est.ci[0] <= reference <= est.ci[1]
    assert abs(np.log(est.p_failure / reference)) < np.log(1.3)


def test_mixture_density_is_normalised():
    """The mixture's density integrates to one (Monte Carlo over itself: E_h[phi / h] =
    1 within 4 standard errors)."""
    rng = np.random.default_rng(4)
    m = Mixture.at(np.array([[2.0, 0.0], [-1.0, 1.0]]), np.array([0.3, 0.7]))
    u = m.sample(200_000, rng)
    w = np.exp(-0.5 * np.sum(u * u, 1) - np.log(2 * np.pi) - m.log_density(u))
    assert abs(w.mean() - 1) < 4 * w.std() / np.sqrt(u.shape[0])
    assert kish(np.ones(5)) == 5.0 and kish(np.zeros(3)) == 0.0


@pytest.mark.parametrize("method", ["is", "subset"])
def test_the_intervals_cover_the_truth_in_repeated_runs(method):
    """A linear limit state with P = Phi(-3.5) = 2.3e-4: 100 repeated runs, each with
    its own seed; the 95 % intervals hold the truth in at least 90 of them (the
    binomial(100, 0.95) lower 1 % point is 89) and are not uselessly wide (the median
    upper end within 4x the truth: subset simulation's interval rests on the CoV bound
    of fully correlated levels, about 0.9 with 300 samples a level)."""
    truth = stats.norm.sf(3.5)
    a = np.array([0.6, 0.8])
    inside, highs = 0, []
    for seed in range(100):
        g = LimitState(lambda u: 3.5 - u @ a, 2)
        if method == "is":
            est = importance_sampling(g, 3.5 * a, budget=300, batch=100, cov_target=0.0,
                                      seed=seed)
        else:
            est = subset_simulation(g, samples=300, seed=seed)
        inside += est.ci[0] <= truth <= est.ci[1]
        highs.append(est.ci[1])
    assert inside >= 90, inside
    assert np.median(highs) < 4 * truth
