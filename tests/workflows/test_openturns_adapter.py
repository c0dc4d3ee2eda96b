"""The FE model as an OpenTURNS function (workflows.interfaces.openturns_adapter): OpenTURNS' own
algorithms run on it and agree with ``lvstab reliability``."""

import numpy as np
import openturns as ot
import pytest
from scipy import stats

from lvstab.errors import InputError
from workflows.campaigns.api import evaluate
from workflows.campaigns.config import CampaignConfig, default_campaign
from workflows.interfaces.openturns_adapter import joint_distribution, onset_function
from workflows.studies.rare_events import reliability

M_REQ = 0.65  # the threshold on the default campaign (P about 1.6e-6)


def test_the_joint_distribution_is_the_campaigns_input_space():
    """Marginal CDFs as SciPy's, and OpenTURNS' Nataf transform of a correlated
    lognormal-normal pair as :class:`uq.space.InputSpace`'s (both: the normal copula of
    the underlying normals, the same Cholesky factor), to round-off."""
    config = CampaignConfig.model_validate({
        "parameters": {"stiffness_scale": {"dist": "normal", "mean": 1.0, "std": 0.05},
                       "nose_drag_scale": {"dist": "uniform", "low": 0.8, "high": 1.2},
                       "chamber_pressure": {"dist": "lognormal", "mean": 7e6, "std": 4e5}},
        "correlation": [[1, 0.0, -0.4], [0.0, 1, 0.0], [-0.4, 0.0, 1]]})
    joint = joint_distribution(config)
    space = config.space
    assert list(joint.getDescription()) == list(space.names)
    x = space.sample(20, seed=1)
    for j, frozen in enumerate(space.frozen):
        cdf = np.array(joint.getMarginal(j).computeCDF(ot.Sample(x[:, [j]]))).ravel()
        np.testing.assert_allclose(cdf, frozen.cdf(x[:, j]), rtol=1e-10, atol=1e-14)
    u_ot = np.array(joint.getIsoProbabilisticTransformation()(ot.Sample(x)))
    np.testing.assert_allclose(u_ot, space.to_standard_normal(x), atol=1e-8)


def test_a_sample_is_one_batch_and_the_gradient_is_the_onsets():
    """A ``Sample`` of three rows: one call of the FE model for all three, values equal
    to ``lvstab.evaluate``'s onsets; the gradient OpenTURNS sees is ``dM*/dtheta``."""
    f = onset_function()
    x = np.array([[1.0, 1.0, 1.0, 1.0, 7e6], [0.9, 1.1, 1.0, 1.0, 7.2e6],
                  [1.05, 0.9, 1.1, 0.95, 6.8e6]])
    calls = []
    evaluator_call = type(f.evaluator).__call__
    f.evaluator.__class__ = type("Counting", (type(f.evaluator),), {
        "__call__": lambda self, x, **kw: calls.append(len(x)) or evaluator_call(self, x, **kw)})
    y = np.array(f(ot.Sample(x))).ravel()
    assert calls == [3] and f.evaluator.calls == 3
    rows = evaluate(x, outputs=["gradient"])
    np.testing.assert_array_equal(y, rows["onset_mach"].to_numpy())
    grad = np.array(f.gradient(x[1])).ravel()
    # one row alone against the same row in a batch of three: the moved trajectories are
    # integrated as one batch (tolerance 1e-10), which moves the differences by < 1e-7 Mach:
    # compared as d M* / d ln(theta) (Mach per relative change), the inputs' units apart
    np.testing.assert_allclose(grad * x[1], rows.filter(like="d_onset_d_").to_numpy()[1] * x[1],
                               rtol=1e-6, atol=1e-7)
    assert list(f.getInputDescription()) == list(default_campaign().names)


def test_unknown_outputs_are_refused():
    with pytest.raises(InputError, match="outputs: expected onset or a numeric result column"):
        onset_function(outputs=["onset", "flutter_speed"])
    with pytest.raises(InputError, match="outputs: 'margins' needs a vehicle"):
        onset_function(outputs=["rigid_phase_margin_deg"])


def test_openturns_form_agrees_with_lvstab_reliability():
    """OpenTURNS' FORM (Abdo-Rackwitz with the onset's gradient) on the default campaign
    at ``m_req 0.65``: the reliability index of ``lvstab reliability --method form``
    within 0.02 (the issue's bar; both searches stop at 1e-3 relative in g, a few 1e-3
    in beta), the same design point."""
    f = onset_function()
    X = ot.RandomVector(joint_distribution())
    event = ot.ThresholdEvent(ot.CompositeRandomVector(f, X), ot.Less(), M_REQ)
    assert "PythonGradient" in str(f.getGradient())  # the onset's, not finite differences
    solver = ot.AbdoRackwitz()
    solver.setMaximumIterationNumber(50)
    solver.setStartingPoint(X.getMean())
    algo = ot.FORM(solver, event)
    algo.run()
    theirs = algo.getResult()
    ours = reliability(default_campaign(), "form", None, m_req=M_REQ)
    assert theirs.getHasoferReliabilityIndex() == pytest.approx(ours.estimate.beta, abs=0.02)
    x = np.array(theirs.getPhysicalSpaceDesignPoint())
    mine = np.array(list(ours.design_point.values()))
    np.testing.assert_allclose(x, mine, rtol=2e-3)


@pytest.mark.slow  # about a thousand FE onsets
def test_openturns_importance_sampling_agrees_with_lvstab_reliability():
    """OpenTURNS' ``ProbabilitySimulationAlgorithm`` with importance sampling at its
    FORM design point, against ``lvstab reliability --method is``: the two estimates of
    P within three of their combined standard errors, and FORM's beta within 0.02."""
    from distributed import Client

    from workflows.campaigns.cluster import local_cluster

    with local_cluster(2) as cluster, Client(cluster) as client:
        f = onset_function(client=client)
        X = ot.RandomVector(joint_distribution())
        event = ot.ThresholdEvent(ot.CompositeRandomVector(f, X), ot.Less(), M_REQ)
        solver = ot.AbdoRackwitz()
        solver.setStartingPoint(X.getMean())
        algo = ot.FORM(solver, event)
        algo.run()
        u_star = algo.getResult().getStandardSpaceDesignPoint()
        d = len(u_star)
        experiment = ot.ImportanceSamplingExperiment(
            ot.Normal(u_star, [1.0] * d, ot.CorrelationMatrix(d)))
        psa = ot.ProbabilitySimulationAlgorithm(ot.StandardEvent(event), experiment)
        psa.setBlockSize(64)
        psa.setMaximumOuterSampling(16)
        psa.setMaximumCoefficientOfVariation(0.05)
        psa.run()
        r = psa.getResult()
        p, sd = r.getProbabilityEstimate(), r.getStandardDeviation()
        ours = reliability(default_campaign(), "is", client, m_req=M_REQ, budget=1200)
    q, sq = ours.estimate.p_failure, ours.estimate.cov * ours.estimate.p_failure
    assert abs(p - q) <= 3 * np.hypot(sd, sq)
    beta = -stats.norm.ppf(p)
    assert algo.getResult().getHasoferReliabilityIndex() == pytest.approx(
        ours.form.beta, abs=0.02)
    assert 4 < beta < 5.5
