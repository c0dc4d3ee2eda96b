"""What the rare-event methods share (uq.rare_events) and all of them on one problem.

A linear limit state in normal variables (exact ``Phi(-beta)``, ``P_f`` from 1e-2 down
to 1e-7) through FORM, SORM and importance sampling against OpenTURNS, and the
limit state a surrogate assists. Each method on its own: tests/uq/test_form.py and
tests/uq/test_simulation.py; the analytic limit states in
tests/uq/analytic_limit_states.py.
"""

import numpy as np
import openturns as ot
import pytest
from scipy import stats

from tests.uq.analytic_limit_states import (
    linear,
    ot_form,
    ot_standard_event,
)
from uq.distributions import Normal
from uq.form import form, sorm
from uq.model import Predicted
from uq.simulation import importance_sampling
from uq.space import InputSpace

ot.RandomGenerator.SetSeed(20261215)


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


