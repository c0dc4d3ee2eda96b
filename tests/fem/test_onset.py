import numpy as np
import pytest

from fem.onset import onset_mach, sweep_grid
from fem.parameters import Parameters
from fem.reference import loop_onset
from fem.trajectory import tabulated_profile
from fem.vehicle import default_vehicle


@pytest.fixture(scope="module")
def vehicle():
    return default_vehicle()


def test_default_vehicle_flutters_in_the_transonic_range(vehicle):
    """Spec section 7 and the paper's Figure 8: the first bending branch flutters,
    onset between Mach 0.8 and 1.5 (paper 1.03); the rigid body is unstable from low
    Mach (no fins)."""
    o = onset_mach(vehicle, Parameters()).as_dict()
    assert o["status"] == "ok" and not o["censored"]
    assert 0.8 < o["mach"] < 1.5
    assert o["type"] == "flutter" and o["branch"] == 1
    assert o["frequency"] == pytest.approx(vehicle.omega1, rel=0.1)
    assert o["rigid_mach"] == pytest.approx(0.05) and o["rigid_type"] == "flutter"
    assert o["end_mach"] == 2.8


def test_kernel_agrees_with_the_plain_loop_baseline(vehicle):
    """Loop assembly, full model, SciPy eigenvalues on a 0.01 grid around the onset;
    the baseline's own error is its linear interpolation of sigma over 0.01 Mach."""
    o = onset_mach(vehicle, Parameters())
    ref = loop_onset(vehicle, Parameters(), np.round(np.arange(0.95, 1.15, 0.01), 10))
    assert not ref["censored"] and ref["type"] == o.type[0]
    assert o.mach[0] == pytest.approx(ref["mach"], abs=1e-3)


def test_reduced_and_full_agree_on_perturbed_samples(vehicle, rng):
    n = 3
    p = Parameters(stiffness_scale=rng.normal(1, 0.05, n),
                   normal_force_scale=rng.normal(1, 0.1, n),
                   nose_drag_scale=rng.normal(1, 0.1, n), friction_scale=rng.normal(1, 0.1, n),
                   chamber_pressure=rng.normal(7e6, 2.45e5, n))
    reduced = onset_mach(vehicle, p, method="reduced")
    full = onset_mach(vehicle, p, method="full")
    np.testing.assert_allclose(reduced.mach, full.mach, atol=1e-3)
    assert list(reduced.type) == list(full.type)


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


def test_stiffer_vehicle_goes_unstable_later(vehicle):
    o = onset_mach(vehicle, Parameters(stiffness_scale=np.array([0.9, 1.0, 1.1])))
    assert o.mach[0] < o.mach[1] < o.mach[2]


def test_censored_below_the_onset(vehicle):
    o = onset_mach(vehicle, Parameters(), mach_max=0.9)
    assert o.censored[0] and o.mach[0] == pytest.approx(0.9) and o.type[0] == ""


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


def test_a_window_narrower_than_the_old_grid_is_found(vehicle):
    """A chamber pressure spike between Mach 0.6 and 0.65 makes bending mode 1 flutter
    inside it; the old 0.05 grid stepped over it and reported 1.0524."""
    spike = tabulated_profile([0, 0.6, 0.625, 0.65], [1, 1, 2, 1])
    o = onset_mach(vehicle, Parameters(), profile=spike).as_dict()
    assert 0.6 < o["mach"] < 0.65 and o["type"] == "flutter" and o["branch"] == 1
    full = onset_mach(vehicle, Parameters(), profile=spike, method="full").as_dict()
    assert full["mach"] == pytest.approx(o["mach"], abs=1e-4)


def test_the_grid_never_steps_over_w_min_and_holds_the_knots():
    end = np.array([2.8, 1.7, 0.9])
    grid = sweep_grid(0.05, end, 0.01, knots=np.array([0.6, 0.6123, 1.0, 5.0]))
    assert grid.shape[0] == 3
    for row, e in zip(grid, end, strict=True):
        assert row[0] == 0.05 and row[-1] == e
        assert np.diff(row).max() <= 0.01 + 1e-12 and np.all(np.diff(row) >= 0)
        inside = [k for k in (0.6, 0.6123, 1.0) if k < e]
        assert all(np.any(row == k) for k in inside)


def test_reduced_onsets_converge_to_the_full_model(vehicle):
    """k = 16 modes with the near-axis correction: within 1e-4 Mach of the full model on
    the default vehicle and two perturbed ones (docs/model.md: 2.6e-5 on six)."""
    p = Parameters(stiffness_scale=np.array([1.0, 0.85, 1.15]),
                   normal_force_scale=np.array([1.0, 1.3, 0.7]),
                   chamber_pressure=np.array([7e6, 7.5e6, 6.5e6]))
    reduced = onset_mach(vehicle, p)
    full = onset_mach(vehicle, p, method="full")
    np.testing.assert_allclose(reduced.mach, full.mach, atol=1e-4)
    assert list(reduced.branch) == list(full.branch) == [1, 1, 1]


@pytest.mark.parametrize(("form", "censored"), [("consistent-loads", False), ("body-frame", True)])
def test_model_forms_move_or_remove_the_onset(vehicle, form, censored):
    """docs/model.md: consistent loads move the nominal onset from 1.05 to about 1.25;
    without the velocity-induced terms no elastic branch goes unstable before burnout."""
    o = onset_mach(vehicle.with_model(form), Parameters()).as_dict()
    assert o["censored"] == censored
    if not censored:
        assert 1.2 < o["mach"] < 1.3 and o["branch"] == 1
