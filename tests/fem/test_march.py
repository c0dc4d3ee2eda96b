"""The onset search's march (fem.flight.search.march): the grid it walks never steps over
``w_min`` and holds the pressure profile's knots, so a window as narrow as ``w_min`` is
never skipped; an instability at the sweep's start is the onset there; a sample's result
does not depend on the batch it is marched in."""

import numpy as np
import pytest

from fem.flight.ascent.parameters import Parameters
from fem.flight.ascent.trajectory import tabulated_profile
from fem.flight.definition.vehicle import default_vehicle
from fem.flight.search.march import sweep_grid
from fem.flight.search.onset import onset_mach


@pytest.fixture(scope="module")
def vehicle():
    return default_vehicle()


def test_a_window_narrower_than_the_old_grid_is_found(vehicle):
    """A chamber pressure spike between Mach 0.6 and 0.65 makes bending mode 1 flutter
    inside it; the old 0.05 grid stepped over it and reported 1.0524. Given as a plain
    function the spike has no knots for the grid to hold: the 0.01 spacing alone finds
    it (the window is about 0.03 wide); as a tabulated profile its knots are held too."""
    def spike(mach):
        return np.interp(mach, [0, 0.6, 0.625, 0.65], [1, 1, 2, 1])

    o = onset_mach(vehicle, Parameters(), profile=spike).as_dict()
    assert 0.6 < o["mach"] < 0.65 and o["type"] == "flutter" and o["branch"] == 1
    tabulated = tabulated_profile([0, 0.6, 0.625, 0.65], [1, 1, 2, 1])
    knots = onset_mach(vehicle, Parameters(), profile=tabulated).as_dict()
    assert knots["mach"] == pytest.approx(o["mach"], abs=1e-6)  # the same crossing
    full = onset_mach(vehicle, Parameters(), profile=tabulated, method="full").as_dict()
    assert full["mach"] == pytest.approx(o["mach"], abs=1e-4)  # as the convergence test

def test_the_grid_never_steps_over_w_min_and_holds_the_knots():
    end = np.array([2.8, 1.7, 0.9])
    grid = sweep_grid(0.05, end, 0.01, knots=np.array([0.6, 0.6123, 1.0, 5.0]))
    assert grid.shape[0] == 3
    for row, e in zip(grid, end, strict=True):
        assert row[0] == 0.05 and row[-1] == e
        assert np.diff(row).max() <= 0.01 + 1e-12 and np.all(np.diff(row) >= 0)
        inside = [k for k in (0.6, 0.6123, 1.0) if k < e]
        assert all(np.any(row == k) for k in inside)

def test_a_branch_unstable_at_the_sweep_start_is_the_onset(vehicle):
    """The review's cases: from Mach 1.2 bending mode 1 is already fluttering; with a
    tenth of the stiffness it flutters from lift-off. Both are onsets at the start,
    flagged, never a later crossing of another branch (the old search said censored,
    and Mach 0.5035 on branch 2)."""
    late = onset_mach(vehicle, Parameters(), mach_min=1.2).as_dict()
    soft = onset_mach(vehicle, Parameters(stiffness_scale=0.1)).as_dict()
    for o, start in ((late, 1.2), (soft, 0.05)):
        assert o["at_start"] and not o["censored"] and o["mach"] == start
        assert o["type"] == "flutter" and o["branch"] == 1
    assert not onset_mach(vehicle, Parameters()).at_start[0]

def test_batching_does_not_change_results(vehicle, rng):
    n = 5
    p = Parameters(stiffness_scale=rng.normal(1, 0.05, n),
                   chamber_pressure=rng.normal(7e6, 2.45e5, n))
    together = onset_mach(vehicle, p)
    small_chunks = onset_mach(vehicle, p, chunk=60)
    np.testing.assert_array_equal(together.mach, small_chunks.mach)
    for i in (0, 3):  # alone, the trajectory integrator takes other steps (rtol 1e-10)
        alone = onset_mach(vehicle, p.take([i]))
        assert alone.mach[0] == pytest.approx(together.mach[i], abs=1e-8)
