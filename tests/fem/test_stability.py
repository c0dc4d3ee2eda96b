import numpy as np
import pytest

from fem.case import Case
from fem.stability import (
    critical_parameter,
    instability_type,
    match,
    reported_mode,
    rigid_mask,
    track,
)
from fem.validation import THRUST, unit_beam


def synthetic(params: np.ndarray) -> np.ndarray:
    """Columns: two rigid-like eigenvalues at +-1e-3, a flutter pair crossing sigma = 0
    at x = 0.3 with omega = +-5, and a real (divergence) branch crossing at x = 0.7."""
    x = np.asarray(params, dtype=float)
    ones = np.ones_like(x)
    return np.stack([1e-3 * ones, -1e-3 * ones, (x - 0.3) + 5j, (x - 0.3) - 5j,
                     2 * (x - 0.7) + 0j], axis=1)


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


def test_match_follows_crossing_branches():
    previous = np.array([1 + 1j, 2 + 1j])
    current = np.array([2.1 + 1j, 1.1 + 1j])
    order, ambiguous = match(previous, current)
    assert order.tolist() == [1, 0] and not ambiguous
    _, ambiguous = match(np.array([1.0 + 0j, 1.2 + 0j]), np.array([1.1 + 0j, 1.15 + 0j]))
    assert ambiguous


def test_tracking_refines_ambiguous_steps():
    """Two branches cross: a coarse step cannot tell them apart, refinement can."""
    def crossing(params):
        x = np.asarray(params)[:, None]
        return np.concatenate([x + 1j, 1 - x + 1.05j], axis=1) + 0j
    sweep = track(crossing, np.linspace(0, 1, 3), n_rigid=0)
    assert sweep.params.size > 3
    np.testing.assert_allclose(sweep.values[:, 0].real, sweep.params)


def test_types():
    assert instability_type(complex(-1, 3), 1.0) == "stable"
    assert instability_type(complex(1e-7, 3), 1.0) == "stable"  # inside sigma_tol
    assert instability_type(complex(1e-3, 3), 1.0) == "flutter"
    assert instability_type(complex(1e-3, 0), 1.0) == "divergence"


def test_rigid_scatter_is_never_an_onset():
    """Free-free beam under thrust below coalescence: rigid branches scatter with
    sigma ~ 1e-1 (spec section 4) yet no instability is reported."""
    case = Case.from_dict(unit_beam(30, **THRUST))
    crit, sweep = critical_parameter(case.evaluator("load"), 10, 100, n_rigid=2)
    assert crit.censored
    assert sweep.values[:, sweep.rigid].real.max() > 1e-3  # the scatter is there
    assert rigid_mask(sweep.values[0], 2).sum() == 4


def test_coalescence_reports_the_lower_mode_whichever_branch_grows():
    """Which of two coalesced branches carries the growing eigenvalue is round-off; the
    label must not be. A lone unstable branch keeps its own mode number."""
    mode = np.array([0, 0, 1, 1, 2, 2, 3, 3])
    values = np.array([-1.0, 1.0, -5 - 30j, -5 + 30j, 0.1 - 30.05j, 0.1 + 30.05j,
                       -1 - 90j, -1 + 90j])
    upper = values.imag > 0
    upper[:2] = False
    assert reported_mode(values, 5, mode, upper) == 1      # 2 grows, coalesced with 1
    values[5], values[4] = 0.1 + 45j, 0.1 - 45j
    assert reported_mode(values, 5, mode, upper) == 2      # 2 grows alone
    values[7], values[6] = 0.1 + 45.2j, 0.1 - 45.2j
    assert reported_mode(values, 7, mode, upper) == 2      # 3 grows, coalesced with 2


def two_modes(gap: float | None):
    """Two elastic flutter pairs, mode 1 starting at 9 rad/s, mode 2 at 10 rad/s, plus a
    rigid pair at +-1e-3. ``gap=None``: the frequencies cross (9 + 2x and 10 - 2x meet
    at x = 0.25); otherwise an avoided crossing at x = 0.5 where they come within
    ``gap``. Only mode 2 goes unstable, at x = 0.8."""
    def evaluate(params):
        x = np.asarray(params, dtype=float)
        one = np.ones_like(x)
        if gap is None:
            w1, w2 = 9 + 2 * x, 10 - 2 * x
        else:
            h = np.sqrt((x - 0.5) ** 2 + (gap / 2) ** 2)
            w1, w2 = 9.5 - h, 9.5 + h
        s1, s2 = -0.5 * one, x - 0.8
        return np.stack([1e-3 * one, -1e-3 * one, s1 + 1j * w1, s1 - 1j * w1,
                         s2 + 1j * w2, s2 - 1j * w2], axis=1)
    return evaluate


@pytest.mark.parametrize("gap", [None, 0.095])
def test_tracking_through_crossing_and_close_modes(gap):
    """Frequencies that cross, or come within 1 % (0.095 of 9.5): the coarse search
    (11 points) reports what a dense-grid track (2001 points, steps 20x smaller than
    the closest approach) does: mode 2 unstable from x = 0.8 + sigma_tol."""
    evaluate = two_modes(gap)
    dense = track(evaluate, np.linspace(0, 1, 2001), n_rigid=1)
    unstable = np.flatnonzero(dense.unstable()[-1] & ~dense.rigid)
    assert set(dense.mode[unstable]) == {2}
    coarse, _ = critical_parameter(evaluate, 0.0, 1.0, n_rigid=1, n_grid=11)
    omega1 = np.abs(evaluate(np.zeros(1))[0, 2:]).min()  # the lowest elastic at the start
    assert coarse.branch == 2 and coarse.type == "flutter"
    assert coarse.value == pytest.approx(0.8 + 1e-6 * omega1, abs=1e-12)  # sigma linear
    first = np.flatnonzero(dense.unstable()[:, unstable[0]])[0]
    assert dense.params[first - 1] <= coarse.value <= dense.params[first]
