import numpy as np

from fem.case import Case
from fem.critical import critical_parameter
from fem.stability import instability_type, reported_mode, rigid_mask
from fem.validation import THRUST, unit_beam


def synthetic(params: np.ndarray) -> np.ndarray:
    """Columns: two rigid-like eigenvalues at +-1e-3, a flutter pair crossing sigma = 0
    at x = 0.3 with omega = +-5, and a real (divergence) branch crossing at x = 0.7."""
    x = np.asarray(params, dtype=float)
    ones = np.ones_like(x)
    return np.stack([1e-3 * ones, -1e-3 * ones, (x - 0.3) + 5j, (x - 0.3) - 5j,
                     2 * (x - 0.7) + 0j], axis=1)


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


