"""Branch tracking (fem.tracking): crossing branches followed through the crossing,
ambiguous steps refined, close modes kept apart."""

import numpy as np
import pytest

from fem.critical import critical_parameter
from fem.tracking import match, track
from tests.fem.test_stability import two_modes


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
