"""The first instability located (fem.critical): on synthetic branches the first
crossing, divergence when the flutter branch is absent, censored when nothing crosses,
the start flagged when a branch is unstable there, rigid branches never an onset."""


import pytest

from fem.critical import critical_parameter
from tests.fem.test_stability import synthetic


def test_critical_on_synthetic_branches_is_the_first_crossing():
    crit, sweep = critical_parameter(synthetic, 0.0, 1.0, n_rigid=1)
    assert crit.type == "flutter"
    # sigma is linear in x here, so the secant step inside the bracket is exact: the
    # crossing of sigma_tol = 1e-6 omega_1, omega_1 = 1.4 (the lowest elastic |lambda| at
    # the start: the divergence branch's -1.4)
    assert crit.value == pytest.approx(0.3 + 1.4e-6, abs=1e-12)
    assert crit.frequency == pytest.approx(5.0)
    assert not crit.censored
    assert sweep.rigid.sum() == 2


def test_divergence_when_the_flutter_branch_is_absent():
    def only_real(params):
        return synthetic(params)[:, [0, 1, 4]]
    crit, _ = critical_parameter(only_real, 0.0, 1.0, n_rigid=1)
    assert crit.type == "divergence"
    # sigma = 2 (x - 0.7) crosses sigma_tol = 1e-6 omega_1 (omega_1 = 1.4, the lowest
    # elastic |lambda| at the start) at 0.7 + 0.7e-6, which the secant finds exactly
    assert crit.value == pytest.approx(0.7 + 0.7e-6, abs=1e-12)


def test_censored_when_nothing_crosses():
    crit, _ = critical_parameter(synthetic, 0.0, 0.2, n_rigid=1)
    assert crit.censored and crit.value == 0.2 and crit.type is None


def test_a_branch_unstable_at_the_start_gives_the_start_flagged():
    """Spec section 4 (revised): an elastic branch already unstable where the range
    starts (here the flutter pair crossing at 0.3) is an onset at the start, flagged;
    it must not be dropped in favour of a later crossing (the divergence at 0.7)."""
    crit, _ = critical_parameter(synthetic, 0.4, 1.0, n_rigid=1)
    assert crit.value == 0.4 and crit.at_start and not crit.censored
    assert crit.type == "flutter" and crit.frequency == pytest.approx(5.0)
    assert crit.as_dict()["at_start"] is True


def test_rigid_branches_unstable_at_the_start_are_not_an_onset():
    """The two rigid-like eigenvalues at +-1e-3 are unstable (sigma > sigma_tol) from the
    start, yet only the elastic crossing at 0.3 counts."""
    crit, _ = critical_parameter(synthetic, 0.0, 1.0, n_rigid=1)
    assert not crit.at_start and crit.value == pytest.approx(0.3 + 1.4e-6, abs=1e-12)
