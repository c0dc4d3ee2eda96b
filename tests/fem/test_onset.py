import numpy as np
import pytest

from fem.onset import onset_mach
from fem.parameters import Parameters
from fem.reference import loop_onset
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
