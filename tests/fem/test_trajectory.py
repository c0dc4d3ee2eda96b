"""Trajectories (fem.flight.ascent.trajectory): the end of the burn is found on every machine."""

import numpy as np
import pytest

from fem.flight.ascent.trajectory import Trajectories
from fem.flight.definition.vehicle import default_vehicle
from lvstab.errors import NumericalError
from uq.distributions import Normal
from uq.space import InputSpace

# the default campaign's three trajectory inputs (spec section 10)
SPACE = InputSpace(("nose_drag_scale", "friction_scale", "chamber_pressure"),
                   tuple(Normal(dist="normal", mean=m, std=s) for m, s in
                         ((1.0, 0.1), (1.0, 0.1), (7.0e6, 0.245e6))))


@pytest.fixture(scope="module")
def vehicle():
    return default_vehicle()


def flights(vehicle, x: np.ndarray, **kwargs) -> Trajectories:
    return Trajectories(vehicle, nose_drag_scale=x[:, 0], friction_scale=x[:, 1],
                        chamber_pressure=x[:, 2], **kwargs)


def test_every_sample_burns_out_without_a_mach_limit(vehicle):
    """The integration ends at the last sample's burnout event; whether the dense output
    there reaches the propellant mass or falls a unit of round-off short depends on the
    CPU (before the fix, 10 of 100 single samples raised on an AVX2 machine). Each of
    80 single samples and 10 batches of three must burn out, at a speed where the
    burned mass equals the propellant to the integrator's tolerance."""
    x = SPACE.sample(110, method="lhs", seed=7)
    for i in range(80):
        traj = flights(vehicle, x[i : i + 1])
        assert traj.burnout_speed[0] == pytest.approx(traj.c_end, rel=1e-9)
    for i in range(80, 110, 3):
        traj = flights(vehicle, x[i : i + 3])
        _, _, burned = traj._state_at_speed(traj.burnout_speed[:, None])
        # rtol 1e-10 accumulated over the steps: well inside the 1e-8 counted as burnt
        np.testing.assert_allclose(burned[:, 0], vehicle.propellant_mass, rtol=1e-8)
        assert np.all(traj.burnout_speed <= traj.c_end)


def test_burnout_is_the_same_with_and_without_a_mach_limit(vehicle):
    """A Mach limit above every burnout only shortens the integration's range: the same
    burnout to the integrator's tolerance (rtol 1e-10; event and Newton keep 1e-8)."""
    x = SPACE.sample(6, method="lhs", seed=11)
    free = flights(vehicle, x)
    limited = flights(vehicle, x, max_mach=2.8)
    assert limited.c_end < free.c_end or limited.c_end == pytest.approx(free.c_end)
    np.testing.assert_allclose(limited.burnout_mach, free.burnout_mach, rtol=1e-8)
    np.testing.assert_allclose(limited.burnout_time, free.burnout_time, rtol=1e-8)


def test_some_samples_taken_are_the_batchs_own_numbers(vehicle):
    """``take`` reads the batch's integration: the samples' states, burnouts and chamber
    pressures exactly the batch's at those rows (integrated again in another batch they
    would differ at the tolerance), in the order asked, and their own rows within."""
    x = SPACE.sample(4, method="lhs", seed=5)
    batch = flights(vehicle, x)
    some = batch.take(np.array([3, 1]))
    mach = np.array([[0.3, 1.2, 2.0], [0.5, 0.9, 1.7]])
    for name in ("time", "altitude", "burned", "thrust", "dynamic_pressure"):
        np.testing.assert_array_equal(getattr(some.at_mach(mach), name),
                                      getattr(batch.at_mach(mach, np.array([3, 1])), name))
        np.testing.assert_array_equal(getattr(some.at_mach(mach[1:], np.array([1])), name),
                                      getattr(batch.at_mach(mach[1:], np.array([1])), name))
    np.testing.assert_array_equal(some.burnout_mach, batch.burnout_mach[[3, 1]])
    np.testing.assert_array_equal(some.chamber_pressure, x[[3, 1], 2])
    assert some.n == 2 and some.fleet.n == 2
    assert not np.array_equal(batch.burnout_mach[[3, 1]], batch.burnout_mach[[1, 3]])


def test_a_sample_that_does_not_burn_out_in_range_is_refused(vehicle):
    """A limit below burnout leaves late samples at the range's end; without a limit, a
    range too short for the burn still raises (the integration range is the only
    thing shortened here)."""
    x = SPACE.sample(2, method="lhs", seed=3)
    limited = flights(vehicle, x, max_mach=1.0)
    assert np.all(limited.burnout_speed == limited.c_end)
    assert np.all(limited.burnout_mach > 1.0)

    class Short(Trajectories):
        def _solve(self, max_mach):  # a range ending well before burnout
            super()._solve(1.0)

    with pytest.raises(NumericalError, match="did not burn out"):
        Short(vehicle, nose_drag_scale=x[:, 0], friction_scale=x[:, 1],
              chamber_pressure=x[:, 2])
