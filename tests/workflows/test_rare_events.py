"""Rare-event methods wired to the FE model (workflows.studies.rare_events) and the
``lvstab reliability`` command. The methods themselves are checked against exact
answers and OpenTURNS in tests/uq/test_rare_events.py; here: the limit state is the
FE onset, its gradient reaches standard normal space correctly through a
non-normal marginal, the sampling methods run on it, and the command's contract."""

import json

import numpy as np
import pytest
import yaml

from fem.flight.ascent.parameters import Parameters
from fem.flight.definition.vehicle import default_vehicle
from fem.flight.search.onset import onset_mach
from lvstab.schema import validate
from tests.workflows.test_cli import lvstab
from uq.form import form
from workflows.campaigns.cluster import local_cluster
from workflows.campaigns.config import CampaignConfig
from workflows.studies.limit_states import FiniteElementOnsets, fe_limit_state
from workflows.studies.rare_events import reliability

TWO = """\
vehicle: default
parameters:
  stiffness_scale: {dist: normal, mean: 1.0, std: 0.05}
  chamber_pressure: {dist: lognormal, mean: 7.0e6, std: 2.45e5}
design: {method: lhs, samples: 64, seed: 2026}
m_req: 0.85
solver: {modes: 8}
"""
# Eight reduced modes: the FE model still (its onset 1e-4 Mach from sixteen modes'),
# at a third of the cost; the methods are compared on the limit state they share.

# Its module-scoped fixtures are built once: every test of the module on one xdist worker.
pytestmark = pytest.mark.xdist_group("rare-events")


@pytest.fixture(scope="module")
def config() -> CampaignConfig:
    return validate(CampaignConfig, yaml.safe_load(TWO))


@pytest.fixture(scope="module")
def client():
    from distributed import Client
    with local_cluster(2) as cluster, Client(cluster) as c:
        yield c


def test_form_with_onset_gradients_finds_the_design_point_of_the_fe_model(config, client):
    """The limit state's gradient in ``u`` (the onset's dM*/dtheta through the lognormal
    marginal's Jacobian) matches central differences of the FE limit state, and FORM's
    design point is on the limit state of the FE model (an independent onset there is
    ``m_req``)."""
    onsets = FiniteElementOnsets(config, client)
    g = fe_limit_state(onsets, config.m_req)
    u0 = np.array([-1.0, 0.5])
    _, grad = g.with_gradient(u0[None])
    # h in u: truncation error of order h^2 times the third derivative (1e-5 relative);
    # the onsets' location error (1e-7 Mach or less: bisection to 1e-3, a secant step)
    # adds about 1e-5 / h
    h = 1e-2
    moved = np.concatenate([u0 + h * np.eye(2), u0 - h * np.eye(2)])
    values = g(moved)
    central = (values[:2] - values[2:]) / (2 * h)
    np.testing.assert_allclose(grad[0], central, rtol=1e-3)
    f = form(g, tol=1e-5)
    assert f.calls <= 50  # the bar for FORM with gradients
    x = config.space.from_standard_normal(f.design_point)[0]
    o = onset_mach(default_vehicle(), Parameters(stiffness_scale=x[0], chamber_pressure=x[1]),
                  k=config.solver.modes)
    # the search stops at |g| <= 1e-5 |g(0)|; the onset is located to about 1e-7 Mach
    assert o.mach[0] == pytest.approx(config.m_req, abs=1e-5)


@pytest.mark.slow  # its minute in `make test-slow`: the suite stays within 10 minutes
def test_sampling_methods_agree_with_form_on_the_fe_model(config, client):
    """With ``m_req = 0.85`` the onset is nearly linear in ``u`` here (SORM's curvatures
    are small), so importance sampling must land within three of its standard errors
    of SORM's answer, widened by SORM's own asymptotic error (a few percent at
    ``beta`` near 2.5: the 10 % allowed below); subset simulation within three of
    its (much larger) standard errors."""
    s = reliability(config, "sorm", client)
    assert max(abs(k) for k in s.estimate.details["curvatures"]) < 0.1
    is_ = reliability(config, "is", client, budget=600)
    assert is_.estimate.cov < 0.1 and is_.n_fe <= 600
    p, sd = is_.estimate.p_failure, is_.estimate.cov * is_.estimate.p_failure
    assert abs(p - s.estimate.p_failure) <= 3 * sd + 0.1 * s.estimate.p_failure
    sub = reliability(config, "subset", client, budget=1400)
    assert sub.n_fe <= 1400
    assert abs(sub.estimate.p_failure - p) <= 3 * sub.estimate.cov * sub.estimate.p_failure + 3 * sd
    d = is_.as_dict()
    assert set(d) >= {"method", "p_failure", "ci", "cov", "beta", "design_point", "importance",
                      "n_fe", "n_surrogate", "m_req"}
    assert set(d["design_point"]) == {"stiffness_scale", "chamber_pressure"}
    assert sum(d["importance"].values()) == pytest.approx(1.0)


@pytest.mark.slow
def test_auto_on_the_fe_model_agrees_with_importance_sampling(config, client):
    """``method="auto"`` on the FE model: one design point (the onset's single branch
    here), the subset check covering it, its interval holding the importance sampling
    estimate at FORM's point (within their combined 3 standard errors)."""
    auto = reliability(config, "auto", client, budget=1200)
    d = auto.as_dict()
    assert d["method"] == "auto" and len(d["details"]["design_points"]) >= 1
    assert d["details"]["check"]["method"] == "subset"
    is_ = reliability(config, "is", client, budget=600)
    a, b = auto.estimate, is_.estimate
    assert abs(a.p_failure - b.p_failure) <= 3 * np.hypot(a.cov * a.p_failure,
                                                          b.cov * b.p_failure)
    assert "note" in is_.estimate.details  # one design point, no check: said so
    assert set(d["design_point"]) == {"stiffness_scale", "chamber_pressure"}


@pytest.mark.slow  # half a minute: a local cluster and a FORM search marched to the end
def test_reliability_command_json_with_branches(tmp_path):
    """``--json --out`` print and write the same document; ``--branches 2`` adds each
    branch's FORM result and the system's (branch 1 is the onset here, branch 2 never
    unstable)."""
    config = tmp_path / "two.yaml"
    config.write_text(TWO)
    out = tmp_path / "form.json"
    r = lvstab("reliability", str(config), "--method", "form", "--branches", "2", "--json",
               "--out", str(out))
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert data == json.loads(out.read_text())
    assert data["method"] == "form" and data["ci"] is None and data["cov"] is None
    assert data["p_failure"] == pytest.approx(
        float(__import__("scipy.stats").stats.norm.sf(data["beta"])))
    assert data["n_surrogate"] == 0 and data["m_req"] == 0.85
    assert [b["mode"] for b in data["branches"]] == [1, 2]
    assert data["branches"][0]["beta"] == pytest.approx(data["beta"], abs=1e-3)
    assert not data["branches"][1]["converged"] and data["system"]["design_points"] == 1
    text = lvstab("reliability", str(config), "--method", "form", "--branches", "2").stdout
    assert "bending mode 2 alone: no FORM design point" in text and "system FORM:" in text


def test_reliability_command_refusals(tmp_path):
    config = tmp_path / "two.yaml"
    config.write_text(TWO)
    for args, message in ((["--method", "form", "--m-req", "2.9"], "--m-req"),
                          (["--method", "is", "--budget", "0"], "--budget"),
                          (["--method", "subset", "--budget", "59"], "three levels"),
                          (["--method", "sideways"], "--method"),
                          (["--branches", "7"], "--branches"),
                          (["--branches", "2", "--target", "rigid_phase_margin_deg",
                            "--limit", "30"], "--branches: the onset's own branches; not with"),
                          (["--method", "form", "--target-cov", "0.1"],
                           "--target-cov: expected 0 < C < 1 with --method auto"),
                          (["--target-cov", "1.5"], "--target-cov: expected 0 < C < 1")):
        bad = lvstab("reliability", str(config), *args)
        assert bad.returncode == 2 and message in bad.stderr
        assert len(bad.stderr.strip().splitlines()) == 1


def test_a_form_search_that_does_not_converge_exits_1_and_writes_nothing(tmp_path):
    out = tmp_path / "form.json"
    r = lvstab("reliability", "--method", "form", "--m-req", "0.65", "--budget", "2",
               "--workers", "1", "--out", str(out))
    assert r.returncode == 1
    assert "no convergence" in r.stderr and "last iterate: stiffness_scale=" in r.stderr
    assert not out.exists() and not list(tmp_path.iterdir())


SOFT = TWO.replace("mean: 1.0, std: 0.05", "mean: 0.5, std: 0.05").replace(
    "mean: 7.0e6, std: 2.45e5", "mean: 1.4e7, std: 4.9e5").replace("m_req: 0.85", "m_req: 2.05")
# half the stiffness at twice the pressure: bending mode 1 flutters near the start, mode 2
# near Mach 2.1 (tests/fem/test_branch_onsets.py), so its own limit state has a design point


@pytest.mark.slow  # half a minute of FE onsets marched to the sweep's end
def test_a_second_branch_has_its_own_design_point(client):
    """On the soft campaign branch 2's design point is on its own limit state (an
    independent onset there has mode 2's onset at ``m_req``), while branch 1 fails at
    the origin already."""
    soft = validate(CampaignConfig, yaml.safe_load(SOFT))
    onsets = FiniteElementOnsets(soft, client, branches=2)
    from workflows.studies.limit_states import branch_limit_states

    g1, g2 = branch_limit_states(onsets, soft.m_req)
    f = form(g2, tol=1e-5)
    x = soft.space.from_standard_normal(f.design_point)[0]
    o = onset_mach(default_vehicle(), Parameters(stiffness_scale=x[0], chamber_pressure=x[1]),
                   k=soft.solver.modes, branches=2)
    assert o.branch_mach[0, 1] == pytest.approx(soft.m_req, abs=1e-5)
    assert g1(np.zeros((1, 2)))[0] < 0  # mode 1 is unstable long before




def test_a_small_budget_subset_simulation_answers_in_json(tmp_path):
    """Subset simulation with a budget too small for the failure domain (three levels
    of 50 FE onsets, ``P_f`` far below 1e-3 at ``M_req = 0.65``): exit 1 as without
    ``--json``, the one line on standard error, and on standard output a JSON document
    saying so: the status, the bound reached (``0.1^3``), the levels, the FE onsets
    spent and the budget, the last iterate; a converged answer says ``converged``."""
    config = tmp_path / "two.yaml"
    config.write_text(TWO)
    r = lvstab("reliability", str(config), "--method", "subset", "--m-req", "0.65",
               "--budget", "150", "--workers", "1", "--json")
    assert r.returncode == 1
    assert "not reached in 3 levels" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    data = json.loads(r.stdout)
    assert data["status"] == "not_converged" and data["method"] == "subset"
    assert data["p_failure_below"] == pytest.approx(1e-3) and data["levels"] == 3
    assert data["budget"] == 150 and 0 < data["n_fe"] <= 150
    assert set(data["last_iterate"]) == {"stiffness_scale", "chamber_pressure"}
    assert "not reached" in data["message"] and data["m_req"] == 0.65
