import numpy as np
import pytest

from fem.flight.onset import onset_mach, sweep_grid
from fem.flight.parameters import Parameters
from fem.flight.trajectory import tabulated_profile
from fem.flight.vehicle import default_vehicle
from tests.oracle import loop_onset


@pytest.fixture(scope="module")
def vehicle():
    return default_vehicle()


def test_default_vehicle_flutters_in_the_transonic_range(vehicle):
    """Spec section 7 and the paper's Figure 8: the first bending branch flutters in the
    transonic range, "about Mach 0.9-1.2" (paper 1.03); its frequency is that of the full
    model's most unstable elastic eigenvalue at the onset; the rigid body is unstable
    from the start (no fins)."""
    from fem.eigen import eigenvalues
    from fem.flight.states import flight_system, trajectories

    o = onset_mach(vehicle, Parameters()).as_dict()
    assert o["status"] == "ok" and not o["censored"] and not o["at_start"]
    assert 0.9 < o["mach"] < 1.2
    assert o["type"] == "flutter" and o["branch"] == 1
    p = Parameters().resolved(vehicle.chamber_pressure)
    values = eigenvalues(flight_system(vehicle, p, np.array([o["mach"]]), trajectories(vehicle, p))
                         .system.matrices()).numpy()[0]
    near = values[np.argsort(np.abs(values.real))[:8]]  # the onset branch sits at sigma ~ 0
    crossing = near[(np.abs(near.imag) > 10) & (near.imag > 0)][0]
    # the kernel reports |omega| at the right end of its final bracket (<= 1e-3 Mach wide),
    # and the branch's frequency falls by about 12 rad/s per unit Mach here: up to
    # 0.012 rad/s, 2e-4 relative, apart (the reduced model itself is within 1e-5)
    assert o["frequency"] == pytest.approx(abs(crossing.imag), rel=3e-4)
    assert o["rigid_mach"] == 0.05 and o["rigid_type"] == "flutter"
    assert o["end_mach"] == 2.8


def test_kernel_agrees_with_the_plain_loop_baseline(vehicle):
    """Loop assembly, full model, SciPy eigenvalues on a 0.01 grid around the onset;
    the baseline's own error is its linear interpolation of sigma over 0.01 Mach."""
    o = onset_mach(vehicle, Parameters())
    ref = loop_onset(vehicle, Parameters(), np.round(np.arange(0.95, 1.15, 0.01), 10))
    assert not ref["censored"] and ref["type"] == o.type[0]
    # the kernel is within 3e-5 of the full model; the baseline interpolates sigma
    # linearly over 0.01 Mach (curvature error ~ 1e-5): 1e-3 is the spec's bisection
    # tolerance, which both must meet
    assert o.mach[0] == pytest.approx(ref["mach"], abs=1e-3)


def test_reduced_and_full_agree_on_perturbed_samples(vehicle, rng):
    n = 3
    p = Parameters(stiffness_scale=rng.normal(1, 0.05, n),
                   normal_force_scale=rng.normal(1, 0.1, n),
                   nose_drag_scale=rng.normal(1, 0.1, n), friction_scale=rng.normal(1, 0.1, n),
                   chamber_pressure=rng.normal(7e6, 2.45e5, n))
    reduced = onset_mach(vehicle, p, method="reduced")
    full = onset_mach(vehicle, p, method="full")
    # docs/model.md: k = 16 with the correction within 2.6e-5 of the full model; 1e-4
    # keeps a factor four for these random draws
    np.testing.assert_allclose(reduced.mach, full.mach, atol=1e-4)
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


def test_each_onset_is_located_to_the_tolerance(vehicle):
    """The spec's contract: the crossing bracketed to 1e-3 Mach or better (four halvings
    of the 0.01 grid step give 6.25e-4), a secant step inside it; nothing to locate at the
    start or when censored."""
    o = onset_mach(vehicle, PERTURBED)
    assert np.all((o.width > 0) & (o.width <= 1e-3))
    assert onset_mach(vehicle, Parameters(), tol=1e-5).width[0] <= 1e-5
    assert onset_mach(vehicle, Parameters(), mach_min=1.2).width[0] == 0


def test_censored_below_the_onset(vehicle):
    o = onset_mach(vehicle, Parameters(), mach_max=0.9)
    assert o.censored[0] and o.mach[0] == pytest.approx(0.9) and o.type[0] is None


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


# every uncertain parameter away from nominal, both ways (spec section 10 names)
PERTURBED = Parameters(stiffness_scale=np.array([0.85, 1.08, 0.95]),
                       normal_force_scale=np.array([1.2, 0.85, 1.1]),
                       nose_drag_scale=np.array([0.85, 1.15, 1.1]),
                       friction_scale=np.array([1.2, 0.8, 1.1]),
                       chamber_pressure=np.array([7.3e6, 6.8e6, 7.2e6]))


def test_kernel_agrees_with_the_loop_oracle_at_perturbed_parameters(vehicle):
    """An independent reference for the wiring of every parameter: the loop oracle
    assembles each state itself (its own damping frequency sqrt(EI) scaling, its own
    normal force scaling, its own terms), on a 0.005 Mach grid around the kernel's
    onset. A kernel onset more than 0.015 off leaves the oracle's window stable or
    unstable throughout (at_start or censored); within it, the two agree to 0.003 Mach
    (the issue's target; the oracle's own error is its linear interpolation over
    0.005 Mach, below 1e-5 here)."""
    o = onset_mach(vehicle, PERTURBED)
    assert len(set(np.round(o.mach, 2))) == 3  # three distinct onsets, not one nominal
    for i in range(3):
        window = np.round(o.mach[i] + np.arange(-0.015, 0.0151, 0.005), 10)
        ref = loop_onset(vehicle, PERTURBED.take([i]), window)
        assert not ref["at_start"] and not ref["censored"], (i, o.mach[i])
        assert o.mach[i] == pytest.approx(ref["mach"], abs=0.003)
        assert ref["type"] == o.type[i]
