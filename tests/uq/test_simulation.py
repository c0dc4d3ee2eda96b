"""The sampling methods (uq.simulation) against exact answers and OpenTURNS: subset
simulation's levels, thresholds and coefficient of variation, importance sampling;
estimates compared within their combined standard errors.
"""

import numpy as np
import openturns as ot
import pytest
from scipy import stats

from tests.uq.analytic_limit_states import (
    linear,
    ot_standard_event,
)
from uq.form import form
from uq.rare_events import LimitState
from uq.simulation import importance_sampling, subset_simulation

ot.RandomGenerator.SetSeed(20261215)


@pytest.mark.parametrize("p_target", [3e-3, 3e-6])  # not a power of p0: a clear level count
def test_subset_simulation_against_exact_and_openturns(p_target):
    beta = -stats.norm.ppf(p_target)
    g = linear(beta, d=2)
    est = subset_simulation(g, samples=2000, p0=0.1, seed=4)
    # Au and Beck's CoV is the estimator's; the estimate is within 3 of them
    assert abs(est.p_failure - p_target) <= 3 * est.cov * p_target
    assert est.details["levels"] == int(np.ceil(np.log10(1 / p_target)))
    _, event = ot_standard_event(f"{beta} - ({1 / np.sqrt(5)}*u0 + {2 / np.sqrt(5)}*u1)",
                                    2)
    algo = ot.SubsetSampling(event)
    algo.setMaximumOuterSampling(2000)
    algo.setConditionalProbability(0.1)
    algo.run()
    res = algo.getResult()
    p_ot, cov_ot = res.getProbabilityEstimate(), res.getCoefficientOfVariation()
    assert abs(est.p_failure - p_ot) <= 3 * np.hypot(est.cov * est.p_failure, cov_ot * p_ot)
    # the two CoV estimates agree on the order of magnitude
    assert 0.5 < est.cov / cov_ot < 2


def test_importance_sampling_matches_openturns():
    beta = -stats.norm.ppf(1e-6)
    g = linear(beta, d=2)
    f = form(g)
    est = importance_sampling(g, f.design_point, budget=2000, cov_target=0.1, seed=5)
    _, event = ot_standard_event(f"{beta} - ({1 / np.sqrt(5)}*u0 + {2 / np.sqrt(5)}*u1)",
                                    2)
    instrumental = ot.Normal(ot.Point(f.design_point), ot.CovarianceMatrix(2))
    algo = ot.ProbabilitySimulationAlgorithm(ot.StandardEvent(event),
                                             ot.ImportanceSamplingExperiment(instrumental))
    algo.setMaximumOuterSampling(2000)
    algo.setBlockSize(1)
    algo.run()
    res = algo.getResult()
    p_ot, sd_ot = res.getProbabilityEstimate(), res.getStandardDeviation()
    assert est.cov <= 0.1
    assert abs(est.p_failure - p_ot) <= 3 * np.hypot(est.cov * est.p_failure, sd_ot)


def test_each_level_threshold_leaves_p0_of_its_samples_below():
    """The threshold is the ``p0 N``-th smallest value of the level (an order statistic
    one off keeps ``p0 N + 1`` seeds and biases every level's probability): checked on
    the first level, whose ``N`` values are the first evaluation the method asks for."""
    calls = []
    base = linear(-stats.norm.ppf(1e-3), d=2)

    def recorded(u):
        v = base(u)
        calls.append(v)
        return v

    est = subset_simulation(LimitState(recorded, 2), samples=1000, p0=0.1, seed=2)
    first = calls[0]
    assert first.size == 1000
    threshold = est.details["thresholds"][0]
    assert np.count_nonzero(first <= threshold) == 100  # p0 N of them, continuous g
    assert threshold == np.sort(first)[99]


def test_subset_cov_is_the_spread_of_repeated_runs():
    """The reported CoV (Au and Beck's, chain correlation included) against the spread
    of 400 independent runs at ``P_f = 1e-3``. Au and Beck take the levels as
    independent, which understates the CoV somewhat (0.80 of the spread here); the
    sample CoV of 400 skewed estimates has a relative standard error near 0.05, so the
    bounds 0.65 .. 1.25 sit three of them or more from it. Without the chains'
    correlation factor the ratio is 0.50: an estimator that understates its own CoV
    fails."""
    beta = -stats.norm.ppf(1e-3)
    runs = [subset_simulation(linear(beta, d=2), samples=1000, p0=0.1, seed=1000 + r)
            for r in range(400)]
    p = np.array([r.p_failure for r in runs])
    spread = p.std(ddof=1) / p.mean()
    assert abs(p.mean() / 1e-3 - 1) < 3 * spread / np.sqrt(p.size)  # unbiased, too
    assert 0.65 < np.mean([r.cov for r in runs]) / spread < 1.25
