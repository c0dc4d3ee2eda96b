"""The rare-event methods (uq.rare_events) against exact answers and OpenTURNS.

Three analytic limit states, as the issue names them: a linear one in normal
variables (exact ``Phi(-beta)``), a parabolic one (its SORM answer known in closed
form, the exact one by quadrature) and a 2-D one with lognormal inputs, with
``P_f`` from 1e-2 down to 1e-7. OpenTURNS solves the same problems; sampling
estimates are compared within their combined standard errors.
"""

import numpy as np
import openturns as ot
import pytest
from scipy import integrate, stats

from uq.distributions import LogNormal, Normal
from uq.model import Predicted
from uq.rare_events import (
    LimitState,
    NotConverged,
    form,
    importance_sampling,
    monte_carlo,
    physical_limit_state,
    sorm,
    subset_simulation,
)
from uq.space import InputSpace

ot.RandomGenerator.SetSeed(20261215)


def linear(beta: float, d: int = 3) -> LimitState:
    """``g = beta - a.u`` with ``|a| = 1``: ``P_f = Phi(-beta)`` exactly."""
    a = np.arange(1.0, d + 1) / np.linalg.norm(np.arange(1.0, d + 1))
    return LimitState(lambda u: beta - u @ a, d,
                      lambda u: (beta - u @ a, np.tile(-a, (len(u), 1))))


def parabolic(beta: float, kappa: float) -> LimitState:
    """``g = beta - u_2 + kappa/2 u_1^2``: one main curvature ``kappa`` at ``(0, beta)``."""
    def values(u):
        return beta - u[:, 1] + 0.5 * kappa * u[:, 0] ** 2

    def gradient(u):
        return values(u), np.column_stack([kappa * u[:, 0], -np.ones(len(u))])

    return LimitState(values, 2, gradient)


def parabolic_exact(beta: float, kappa: float) -> float:
    """``P(u_2 > beta + kappa u_1^2 / 2)`` by quadrature over ``u_1``."""
    f = lambda x: stats.norm.pdf(x) * stats.norm.sf(beta + 0.5 * kappa * x**2)  # noqa: E731
    return integrate.quad(f, -np.inf, np.inf, epsabs=0, epsrel=1e-10)[0]


def ot_standard_event(formula: str, d: int):
    dist = ot.JointDistribution([ot.Normal(0.0, 1.0)] * d)
    names = [f"u{i}" for i in range(d)]
    y = ot.CompositeRandomVector(ot.SymbolicFunction(names, [formula]), ot.RandomVector(dist))
    return dist, ot.ThresholdEvent(y, ot.Less(), 0.0)


def ot_form(event, dist, sorm_too: bool = False):
    solver = ot.AbdoRackwitz()
    solver.setMaximumIterationNumber(200)
    solver.setStartingPoint(dist.getMean())  # FORM/SORM(solver, event): OpenTURNS >= 1.23
    algo = (ot.SORM if sorm_too else ot.FORM)(solver, event)
    algo.run()
    return algo.getResult()


@pytest.mark.parametrize("p_target", [1e-2, 1e-4, 1e-6, 1e-7])
def test_linear_limit_state_form_sorm_and_importance_sampling(p_target):
    beta = -stats.norm.ppf(p_target)
    g = linear(beta)
    f = form(g)
    # FORM is exact here: one HL-RF step from the origin lands on the design point beta a
    assert f.beta == pytest.approx(beta, rel=1e-6) and f.p_failure == pytest.approx(p_target)
    a = np.arange(1.0, 4.0) / np.linalg.norm(np.arange(1.0, 4.0))
    np.testing.assert_allclose(f.importance, a**2, atol=1e-9)
    dist, event = ot_standard_event(f"{beta} - ({a[0]}*u0 + {a[1]}*u1 + {a[2]}*u2)", 3)
    ot_result = ot_form(event, dist)
    assert f.beta == pytest.approx(ot_result.getHasoferReliabilityIndex(), rel=1e-6)
    s = sorm(g, f)  # no curvature: SORM = FORM
    np.testing.assert_allclose(s.details["curvatures"], 0.0, atol=1e-8)
    assert s.p_failure == pytest.approx(p_target, rel=1e-6)
    est = importance_sampling(g, f.design_point, budget=4000, cov_target=0.05, seed=1)
    assert est.cov <= 0.05 and est.calls <= 4000
    # the estimate within 3 of its standard errors of the exact value
    assert abs(est.p_failure - p_target) <= 3 * est.cov * est.p_failure


@pytest.mark.parametrize(("beta", "kappa"), [(2.5, 0.3), (3.5, 0.5), (4.5, -0.1)])
def test_parabolic_limit_state_sorm_matches_closed_form_and_openturns(beta, kappa):
    g = parabolic(beta, kappa)
    f = form(g, start=np.array([0.3, 0.0]), tol=1e-8)  # tight: the checks below are 1e-6
    assert f.beta == pytest.approx(beta, rel=1e-6)
    s = sorm(g, f)
    assert s.details["curvatures"] == pytest.approx([kappa], rel=1e-6)
    # Breitung's formula in closed form for one curvature
    breitung = stats.norm.sf(beta) / np.sqrt(1 + beta * kappa)
    assert s.p_failure == pytest.approx(breitung, rel=1e-6)
    dist, event = ot_standard_event(f"{beta} - u1 + {kappa / 2}*u0^2", 2)
    r = ot_form(event, dist, sorm_too=True)
    assert s.details["breitung"] == pytest.approx(r.getEventProbabilityBreitung(), rel=1e-5)
    assert s.details["hohenbichler"] == pytest.approx(r.getEventProbabilityHohenbichler(),
                                                      rel=1e-5)
    assert s.details["tvedt"] == pytest.approx(r.getEventProbabilityTvedt(), rel=1e-5)
    # and the asymptotic answers are close to the exact one (Tvedt's closest)
    exact = parabolic_exact(beta, kappa)
    assert abs(s.details["tvedt"] / exact - 1) < 0.05
    est = importance_sampling(g, f.design_point, budget=8000, cov_target=0.03, seed=2)
    assert abs(est.p_failure - exact) <= 3 * est.cov * est.p_failure


def lognormal_space() -> InputSpace:
    return InputSpace(("r", "s"), (LogNormal(dist="lognormal", mean=7.0, std=0.7),
                                   LogNormal(dist="lognormal", mean=3.0, std=0.45)))


def lognormal_exact(space: InputSpace) -> float:
    """``P(r < s)``: ``ln r - ln s`` is normal."""
    (fr, fs) = space.frozen
    mu = np.log(fr.kwds["scale"]) - np.log(fs.kwds["scale"])
    sd = np.hypot(fr.kwds["s"], fs.kwds["s"])
    return float(stats.norm.cdf(-mu / sd))


def test_lognormal_inputs_through_the_nataf_transform():
    """``g = r - s`` in physical units, its gradient taken to ``u`` by the Jacobian:
    the failure surface is a plane in ``u`` (``ln r = ln s``), so FORM is exact."""
    space = lognormal_space()
    exact = lognormal_exact(space)
    g = physical_limit_state(space, lambda x: x[:, 0] - x[:, 1],
                             lambda x: (x[:, 0] - x[:, 1],
                                        np.tile([1.0, -1.0], (len(x), 1))))
    f = form(g, tol=1e-8)
    assert f.p_failure == pytest.approx(exact, rel=1e-5)
    x_star = space.from_standard_normal(f.design_point)[0]
    assert x_star[0] == pytest.approx(x_star[1], rel=1e-4)  # on the limit state
    r, s = (ot.LogNormalMuSigma(m.mean, m.std).getDistribution() for m in space.marginals)
    dist = ot.JointDistribution([r, s])
    y = ot.CompositeRandomVector(ot.SymbolicFunction(["r", "s"], ["r - s"]),
                                 ot.RandomVector(dist))
    ot_result = ot_form(ot.ThresholdEvent(y, ot.Less(), 0.0), dist)
    assert f.beta == pytest.approx(ot_result.getHasoferReliabilityIndex(), rel=1e-5)
    np.testing.assert_allclose(x_star, np.array(ot_result.getPhysicalSpaceDesignPoint()),
                               rtol=1e-4)
    mc = monte_carlo(g, 200_000, seed=3)
    assert mc.ci[0] <= exact <= mc.ci[1]


def test_gradient_free_form_uses_forward_differences():
    g = linear(3.0)
    plain = LimitState(g._values, 3)
    f = form(plain)
    assert f.beta == pytest.approx(3.0, rel=1e-6)
    # the first gradient d + 1 = 4 calls; then per iterate its trial values (one, or two
    # where the line search halves) and d = 3 differences at the step taken: no gradient
    # at a rejected trial
    assert f.calls == plain.calls and 4 + 4 * f.iterations <= f.calls <= 4 + 5 * f.iterations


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


def test_form_that_cannot_converge_says_so_with_its_last_iterate():
    g = LimitState(lambda u: 1.0 + u[:, 0] ** 2, 1,
                   lambda u: (1.0 + u[:, 0] ** 2, 2 * u))  # never zero; gradient 0 at 0
    with pytest.raises(NotConverged) as info:
        form(g, max_iterations=5)
    assert info.value.last.shape == (1,)


class _Biased:
    """A 'surrogate' of ``onset = 1 + a.u`` with a bias of 0.02 and std 0.02."""

    names = ("a", "b")

    def __init__(self, space):
        self.space = space

    def predict(self, x):
        u = self.space.to_standard_normal(x)
        return Predicted(1.02 + 0.1 * u.sum(axis=1) / np.sqrt(2), np.full(len(x), 0.02))


def test_assisted_limit_state_verifies_the_band_and_only_the_band():
    """Onset ``1 + 0.1 a.u``, ``m_req = 0.6``: ``P_f = Phi(-4)`` exactly. The biased model
    alone would give ``Phi(-4.2)``; with the band verified the estimate is exact's."""
    from uq.rare_events import AssistedLimitState
    space = InputSpace(("a", "b"), (Normal(dist="normal", mean=0.0, std=1.0),) * 2)
    calls = []

    def verify(x):
        calls.append(len(x))
        return 1.0 + 0.1 * x.sum(axis=1) / np.sqrt(2)

    g = AssistedLimitState(_Biased(space), space, 0.6, verify)
    f = form(g)  # on the assisted limit state: the design point is the true one
    assert f.beta == pytest.approx(4.0, rel=1e-3)
    est = importance_sampling(g, f.design_point, budget=4000, cov_target=0.05, seed=6)
    exact = stats.norm.sf(4.0)
    assert abs(est.p_failure - exact) <= 3 * est.cov * est.p_failure
    assert 0 < g.verified == sum(calls) < g.calls  # rows far from the limit state: the model's


def test_form_never_spends_more_than_its_budget():
    g = parabolic(3.5, 0.5)
    with pytest.raises(NotConverged, match="no convergence within 3 limit-state"):
        form(g, start=np.array([2.0, 0.0]), max_calls=3)
    assert g.calls <= 3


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


def test_form_beta_is_negative_when_the_origin_fails():
    """``g(0) < 0``: the design point lies on the safe side of the origin's failure, and
    ``beta = alpha . u*`` is negative (``P_f = Phi(-beta) > 0.5``), not ``|u*|``."""
    g = linear(-1.5)
    f = form(g)
    assert f.beta == pytest.approx(-1.5, rel=1e-6)
    assert f.p_failure == pytest.approx(stats.norm.cdf(1.5), rel=1e-6)
    assert form(g, start=np.full(3, 2.0)).beta == pytest.approx(-1.5, rel=1e-6)


@pytest.mark.parametrize("name", ["RSSpeedReducerShaft", "RSDampedOscillator"])
def test_form_with_forward_differences_converges_in_150_calls(name):
    """The 5-D speed-reducer shaft and the 8-D damped oscillator (uqtestfuns): FORM
    with forward differences in at most 150 limit-state calls (trial steps value only,
    SLSQP where HL-RF oscillates), at OpenTURNS' design point (Cobyla on the same
    function: beta within 1e-3, the two tolerances')."""
    from tests.uq.reliability_problems import limit_state, values

    g = limit_state(name)
    f = form(g)
    assert f.calls <= 150, f.calls
    h, d = values(name)
    scale = abs(float(h(np.zeros((1, d)))[0]))  # OpenTURNS' tolerance is absolute
    fun = ot.PythonFunction(d, 1, lambda u: [float(h(np.array([u]))[0]) / scale])
    dist = ot.JointDistribution([ot.Normal(0.0, 1.0)] * d)
    event = ot.ThresholdEvent(ot.CompositeRandomVector(fun, ot.RandomVector(dist)),
                              ot.Less(), 0.0)
    solver = ot.Cobyla()
    solver.setMaximumCallsNumber(20000)
    solver.setStartingPoint(dist.getMean())
    algo = ot.FORM(solver, event)
    algo.run()
    assert f.beta == pytest.approx(algo.getResult().getHasoferReliabilityIndex(), abs=1e-3)
