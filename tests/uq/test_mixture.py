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


def test_cross_entropys_follow_on_density_is_the_defensive_one_its_weights_came_from():
    """The density a cross-entropy run hands on (``details["_density"]``, which
    :func:`uq.mixture.more_samples` draws the follow-on rows from, to be pooled with the
    run's) is the one the run's weights came from: each failing row's term is ``phi /
    h`` of it (to round-off), ``h`` holds the standard normal at the defensive share
    (its first component: weight ``DEFENSIVE``, mean 0, unit variances), so ``phi / h
    <= 1 / DEFENSIVE`` everywhere (checked opposite every adapted component, at the
    origin and on 200 wide draws), where the adapted mixture alone exceeds it (16 at
    the origin); and the follow-on rows' weights keep that bound."""
    from uq.mixture import DEFENSIVE, more_samples

    g = LimitState(four_branch, 2)
    est = cross_entropy(g, components=6, budget=2000, seed=5)
    h = est.details["_density"]
    failing, terms = est.details["_failing"], est.details["_terms"]
    log_phi = -0.5 * np.sum(failing**2, axis=1) - np.log(2 * np.pi)
    np.testing.assert_allclose(terms[terms > 0], np.exp(log_phi - h.log_density(failing)),
                               rtol=1e-12)
    assert h.weights[0] == pytest.approx(DEFENSIVE)
    np.testing.assert_array_equal(h.means[0], 0.0)
    np.testing.assert_array_equal(h.variances[0], 1.0)
    adapted = type(h)(h.weights[1:] / h.weights[1:].sum(), h.means[1:], h.variances[1:])
    far = -4.0 * h.means[1:] / np.linalg.norm(h.means[1:], axis=1, keepdims=True)
    u = np.vstack([far, [[0.0, 0.0]], np.random.default_rng(6).normal(size=(200, 2)) * 3])
    log_phi_u = -0.5 * np.sum(u**2, axis=1) - np.log(2 * np.pi)
    assert np.all(np.exp(log_phi_u - h.log_density(u)) <= 1 / DEFENSIVE * (1 + 1e-12))
    assert np.exp(log_phi_u - adapted.log_density(u)).max() > 1 / DEFENSIVE  # the bound binds
    more = more_samples(g, h, budget=500, seed=7)
    assert more.terms.max() <= 1 / DEFENSIVE * (1 + 1e-12)
