"""Several design points (uq.design_points): found per component and by spread
searches, merged by direction, and the system FORM estimate of their union against the
exact probability of linear components and Ditlevsen's bounds."""

import numpy as np
import pytest
from scipy import stats

from uq.design_points import component_design_points, distinct, search_design_points, system_form
from uq.form import form
from uq.rare_events import LimitState

S2 = np.sqrt(2.0)


def four_branch_components() -> list:
    """The four-branch series system (Waarts 2000, ``k = 6``: uqtestfuns' FourBranch, the
    same values) as its four components."""
    return [lambda u: 3 + 0.1 * (u[:, 0] - u[:, 1]) ** 2 - (u[:, 0] + u[:, 1]) / S2,
            lambda u: 3 + 0.1 * (u[:, 0] - u[:, 1]) ** 2 + (u[:, 0] + u[:, 1]) / S2,
            lambda u: (u[:, 0] - u[:, 1]) + 6 / S2,
            lambda u: (u[:, 1] - u[:, 0]) + 6 / S2]


def four_branch(u: np.ndarray) -> np.ndarray:
    return np.min([c(u) for c in four_branch_components()], axis=0)


def test_the_four_branch_system_has_four_design_points_found_both_ways():
    """Per component: beta 3 in each of the four diagonal directions; searched on the
    system alone from spread starts: the same four; the system's values are
    uqtestfuns' FourBranch's."""
    from tests.uq.reliability_problems import values

    comps = [LimitState(c, 2) for c in four_branch_components()]
    forms = component_design_points(comps)
    assert [round(f.beta, 6) for f in forms] == [3.0, 3.0, 3.0, 3.0]
    found = search_design_points(LimitState(four_branch, 2), seed=1)
    assert sorted(round(f.beta, 4) for f in found) == [3.0, 3.0, 3.0, 3.0]
    u = np.random.default_rng(0).standard_normal((50, 2)) * 3
    # (theirs maps u through Phi and the normal's inverse CDF: round-off of 1e-8 at |u| ~ 9)
    np.testing.assert_allclose(four_branch(u), values("FourBranch")[0](u), atol=1e-7)
    directions = np.stack([f.alpha for f in found])
    assert np.all(np.abs(np.abs(directions) - 1 / S2) < 1e-3)  # the diagonals
    # merging: the same point twice is one
    assert len(distinct([forms[0], forms[0], forms[1]])) == 2


def test_system_form_is_exact_for_linear_components():
    """Two linear components: the union's probability is 1 - Phi_2(beta; rho) exactly;
    the system estimate gives it (Genz's integration to a relative 1e-6 of the
    smallest probability) and lies inside Ditlevsen's bounds; one component is FORM."""
    a1, a2 = np.array([1.0, 0.0]), np.array([0.6, 0.8])
    comps = [LimitState(lambda u: 3.0 - u @ a1, 2), LimitState(lambda u: 3.5 - u @ a2, 2)]
    forms = [form(c) for c in comps]
    rho = 0.6
    both = stats.multivariate_normal(mean=[0, 0], cov=[[1, rho], [rho, 1]], abseps=1e-12,
                                     releps=1e-9).cdf([-3.0, -3.5])
    exact = stats.norm.sf(3.0) + stats.norm.sf(3.5) - both
    s = system_form(forms)
    assert s.p_failure == pytest.approx(exact, rel=1e-4)
    slack = 1e-6 * s.p_failure  # Genz's relative tolerance; a bound may be exact
    assert s.bounds[0] - slack <= s.p_failure <= s.bounds[1] + slack
    assert s.correlation[0, 1] == pytest.approx(rho, abs=1e-9)
    single = system_form(forms[:1])
    assert single.p_failure == pytest.approx(stats.norm.sf(forms[0].beta), rel=1e-12)
    # Ditlevsen's bounds of the four-branch system hold its linearised union
    four = system_form(component_design_points([LimitState(c, 2)
                                                for c in four_branch_components()]))
    slack = 1e-6 * four.p_failure  # disjoint or independent pairs: the lower bound is exact
    assert four.bounds[0] - slack <= four.p_failure <= four.bounds[1] + slack
    # opposite half spaces are disjoint, neighbouring ones independent (orthogonal)
    q = stats.norm.sf(3.0)
    assert four.p_failure == pytest.approx(4 * q - 4 * q**2, rel=1e-5)
