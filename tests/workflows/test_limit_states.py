"""The FE limit states (workflows.studies.limit_states): a failed solve is a failure, the
FE onset is a uq model like the surrogate, each branch's limit state is its own onset,
and a censored onset or branch is continued past the sweep's end so that FORM still
sees the way to failure from a loop stable over the whole sweep."""

import numpy as np
import pytest

import tests.workflows.test_rare_events as rare_events
from fem.flight.ascent.parameters import Parameters
from fem.flight.definition.vehicle import default_vehicle
from fem.flight.search.onset import onset_mach
from uq.form import form
from workflows.studies.limit_states import FiniteElementOnsets, _margin, fe_limit_state
from workflows.studies.rare_events import reliability

# Its module-scoped fixtures (the rare-event tests', imported) are built once: every test
# of the module on one xdist worker.
pytestmark = pytest.mark.xdist_group("limit-states")
config, client = rare_events.config, rare_events.client  # the fixtures, by name


def test_the_limit_state_counts_failed_solves_as_failures(config, client):
    """A sample the kernel cannot compute is never safe: ``g = -inf``."""
    onsets = FiniteElementOnsets(config, client)
    r = onsets(np.array([[1.0, 7.0e6], [-1.0, 7.0e6]]))  # a negative stiffness: failed
    assert list(r["status"]) == ["ok", "failed"] and onsets.calls == 2
    g = _margin(r, config.m_req)
    assert np.isfinite(g[0]) and g[1] == -np.inf
    assert np.isnan(onsets.onset(np.array([[-1.0, 7.0e6]]))[0])


def test_the_fe_onset_is_a_uq_model_like_the_surrogate(config, client):
    """``FiniteElementOnsets.predict``: its onsets, exact (std 0), in its domain, and the
    input names of its config, so ``uq``'s methods take it where they take a surrogate."""
    onsets = FiniteElementOnsets(config, client)
    x = config.space.from_standard_normal(np.array([[0.0, 0.0], [-1.0, 0.5]]))
    p = onsets.predict(x)
    assert onsets.names == ("stiffness_scale", "chamber_pressure")
    np.testing.assert_array_equal(p.mean, onsets.onset(x))
    assert (p.std == 0).all() and not p.out_of_domain.any()


def test_each_branch_limit_state_is_its_own_onset(config, client):
    """``g_k(u)`` and its gradient are branch k's own onset and ``dM_k/dtheta`` taken to
    ``u`` (the onset kernel asked directly, at the same point: the same numbers to the
    gradients' batch round-off), here at a point where branch 1 is the onset and branch
    2 never goes unstable (censored: its continuation past the sweep's end, above it,
    with that continuation's gradient)."""
    from workflows.studies.limit_states import branch_limit_states

    onsets = FiniteElementOnsets(config, client, branches=2)
    g1, g2 = branch_limit_states(onsets, config.m_req)
    u = np.array([[-0.5, 0.3]])
    x = config.space.from_standard_normal(u)[0]
    o = onset_mach(default_vehicle(), Parameters(stiffness_scale=x[0], chamber_pressure=x[1]),
                   k=config.solver.modes, branches=2, gradient=True, beyond=True)
    value, grad = g1.with_gradient(u)
    assert value[0] == pytest.approx(o.branch_mach[0, 0] - config.m_req, abs=1e-12)
    jacobian = config.space.jacobian(u)[0]
    np.testing.assert_allclose(grad[0], o.branch_gradient[0, 0, [0, 4]] @ jacobian, rtol=1e-6)
    assert bool(o.branch_censored[0, 1]) and o.branch_beyond[0, 1] > o.end_mach[0]
    value2, grad2 = g2.with_gradient(u)
    # computed apart (a worker's chunk, this process): the eigenvalues' round-off over
    # the continuation's rate, 1e-11 Mach
    assert value2[0] == pytest.approx(o.branch_beyond[0, 1] - config.m_req, abs=1e-9)
    np.testing.assert_allclose(grad2[0], o.branch_beyond_gradient[0, 1, [0, 4]] @ jacobian,
                               rtol=1e-6)


@pytest.mark.slow  # a minute: three FORM searches, each onset marched to the sweep's end
def test_each_branch_is_its_own_limit_state(config, client):
    """``branches=2``: on the default-like campaign branch 1 is the system (the same design
    point as the lowest onset's FORM) and branch 2 never goes unstable (no design point:
    said so)."""
    study_result = reliability(config, "form", client, branches=2)
    rows = study_result.branches
    assert [r["mode"] for r in rows] == [1, 2]
    assert rows[0]["converged"] and not rows[1]["converged"]
    assert rows[0]["beta"] == pytest.approx(study_result.estimate.beta, abs=1e-3)
    assert study_result.system["design_points"] == 1
    assert study_result.system["p_failure"] == pytest.approx(rows[0]["p_failure"], rel=1e-6)


def test_a_closed_loop_stable_over_the_sweep_still_shows_form_its_way():
    """The two-region campaign (benchmarks/two-region.yaml): its closed loop is stable
    to the sweep's end at the origin, so the onset is censored there. The limit state
    continues it past the end (``beyond_mach``, with its own gradient), and FORM from
    the origin reaches the slow actuator's design point, where an independent FE onset
    is ``m_req``; the margins it never reads are not computed."""
    from benchmarks.two_region import config as two_region

    config, base = two_region()
    onsets = FiniteElementOnsets(config, None, base=base)
    nominal = onsets(np.array([[1.0, 14.0, 40.0]]), gradients=True)
    assert bool(nominal["censored"].iloc[0])
    assert nominal["rigid_phase_margin_deg"].isna().all()  # not asked for: not computed
    g = fe_limit_state(onsets, config.m_req)
    value, grad = g.with_gradient(np.zeros((1, 3)))
    end = float(nominal["end_mach"].iloc[0])
    assert value[0] == pytest.approx(float(nominal["beyond_mach"].iloc[0]) - config.m_req)
    assert value[0] > end - config.m_req and np.all(np.isfinite(grad))
    f = form(g, max_calls=60)
    x = config.space.from_standard_normal(f.design_point)
    assert x[0, 2] < 20.0  # the actuator's bandwidth, most of the way
    check = onsets(x)
    assert not bool(check["censored"].iloc[0])
    # FORM stops at |g| <= 1e-3 |g(0)| (|g(0)| = 1.8): the same onset, evaluated again
    assert float(check["onset_mach"].iloc[0]) == pytest.approx(config.m_req, abs=2e-3)


def test_a_censored_branch_is_continued_too():
    """``--branches`` on the closed loop: each branch's own limit state continues its
    censored onset past the sweep's end with that continuation's gradient, so FORM on
    the gyro's branch (4) has a direction at the origin, toward the gyro moving aft."""
    from benchmarks.two_region import config as two_region
    from workflows.studies.limit_states import branch_limit_states

    config, base = two_region()
    onsets = FiniteElementOnsets(config, None, base=base, branches=4)
    g4 = branch_limit_states(onsets, config.m_req)[3]
    u = np.array([[0.0, 2.0, 0.0]])  # the gyro 4.2 m aft of nominal: branch 4 leads
    value, grad = g4.with_gradient(u)
    r = onsets(config.space.from_standard_normal(u))
    assert bool(r["branch_4_censored"].iloc[0])
    assert value[0] == pytest.approx(float(r["branch_4_beyond_mach"].iloc[0]) - config.m_req)
    assert np.all(np.isfinite(grad)) and grad[0, 1] < 0  # aft: toward failure
