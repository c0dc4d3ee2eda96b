"""A censored onset continued past the sweep's end (``onset_mach(..., beyond=True)``):
the limit state of a closed loop stable over the whole sweep, which a constant would
leave without a direction."""

import numpy as np
import pytest

from fem.flight.ascent.parameters import Parameters
from fem.flight.ascent.states import trajectories
from fem.flight.ascent.variants import Variants, build_fleet
from fem.flight.definition.spec import default_controlled_spec
from fem.flight.definition.vehicle import Vehicle
from fem.flight.search.beyond_end import BEYOND_RATE
from fem.flight.search.march import RIGID_SIGMA_TOL
from fem.flight.search.onset import onset_mach
from fem.flight.search.solver import Solver
from fem.stability import SIGMA_TOL

# the controlled vehicle's closed loop: censored at these gyro stations and actuator
# bandwidths, the gyro's bending branch least stable at the end at 18 m, the rigid-body
# loop's at 25 rad/s; the last two go unstable inside the sweep
GYRO = np.array([18.0, 14.0, 14.0, 22.0])
OMEGA = np.array([40.0, 25.0, 40.0, 14.0])
PATHS = ("control/rate_gyro", "control/actuator/omega")


def params(gyro: np.ndarray, omega: np.ndarray) -> Parameters:
    return Parameters(stiffness_scale=np.ones(gyro.size),
                      variants=Variants(values={PATHS[0]: gyro, PATHS[1]: omega}))


@pytest.fixture(scope="module")
def vehicle():
    return Vehicle(default_controlled_spec())


@pytest.fixture(scope="module")
def onset(vehicle):
    return onset_mach(vehicle, params(GYRO, OMEGA), beyond=True, gradient=True)


def test_only_censored_samples_are_continued_and_above_the_end(onset):
    censored = onset.censored
    assert censored.tolist() == [True, True, True, False]
    assert np.all(onset.beyond_mach[censored] > onset.end_mach[censored])
    assert np.all(np.isnan(onset.beyond_mach[~censored]))
    assert np.all(np.isnan(onset.beyond_gradient[~censored]))


def test_the_continuation_is_the_growth_rate_lacking_at_the_end(vehicle, onset):
    """The reference: the same flight state at the sweep's end solved on its own (no
    march), its least stable eigenvalue of modulus above the neutral band; the kernel's
    number is the end plus that growth rate's deficit at ``BEYOND_RATE omega_1`` per
    Mach. Both solve the same state: equal to the eigenvalues' round-off."""
    p = params(GYRO, OMEGA)
    fleet, _ = build_fleet(vehicle, p.variants, p.size)
    q = p.with_fleet(fleet).resolved(vehicle.chamber_pressure)
    traj = trajectories(vehicle, q, max_mach=2.8)
    solver = Solver(vehicle, fleet=fleet)
    for row in np.flatnonzero(onset.censored):
        end = float(onset.end_mach[row])
        values = np.asarray(solver(q, traj, np.array([row]), np.array([end])))[0]
        omega1 = vehicle.omega1
        moving = np.abs(values) > RIGID_SIGMA_TOL * omega1
        deficit = SIGMA_TOL * omega1 - values.real[moving].max()
        expected = end + deficit / (BEYOND_RATE * omega1)
        assert onset.beyond_mach[row] == pytest.approx(expected, rel=1e-9)


def test_the_gradient_is_the_continuations_own(vehicle, onset):
    """What made FORM stall before: a gradient that is not the value's. Central
    differences of ``beyond_mach`` by each vehicle path (step 1e-3 of its value, on
    the same branch: no argmax switch within it) agree with ``beyond_gradient`` to the
    truncation error of either difference (relative 1e-3 of the largest component)."""
    names = list(onset.gradient_names)
    for row in np.flatnonzero(onset.censored):
        g0, w0 = GYRO[row], OMEGA[row]
        got = onset.beyond_gradient[row, [names.index(n) for n in PATHS]]
        fd = []
        for j, h in enumerate((1e-3 * g0, 1e-3 * w0)):
            up = params(np.array([g0 + (j == 0) * h]), np.array([w0 + (j == 1) * h]))
            down = params(np.array([g0 - (j == 0) * h]), np.array([w0 - (j == 1) * h]))
            both = [onset_mach(vehicle, q, beyond=True).beyond_mach[0] for q in (up, down)]
            fd.append((both[0] - both[1]) / (2 * h))
        scale = np.max(np.abs(got))
        assert scale > 1e-3  # a direction to follow, not a plateau
        np.testing.assert_allclose(got, fd, atol=1e-3 * scale + 1e-6)


def test_without_the_option_nothing_is_continued(vehicle):
    o = onset_mach(vehicle, params(GYRO[:1], OMEGA[:1]))
    assert o.beyond_mach is None and o.beyond_gradient is None
    assert "beyond_mach" not in o.as_dict()


def test_each_censored_branch_is_continued_and_the_onset_is_the_least(vehicle, onset):
    """With ``branches``: each branch still stable at the end gets its own continuation
    (its own eigenvalues' deficit); a branch found unstable gets none. The onset's is
    the least of them wherever its least stable eigenvalue belongs to one of the six
    (here everywhere: the same number, taken from the same eigenvalue), with the same
    gradient."""
    o = onset_mach(vehicle, params(GYRO, OMEGA), beyond=True, gradient=True, branches=6)
    censored = o.branch_censored
    assert np.all(np.isfinite(o.branch_beyond[censored]))
    assert np.all(np.isnan(o.branch_beyond[~censored]))
    assert np.all(o.branch_beyond[censored] > np.repeat(o.end_mach[:, None], 6, 1)[censored])
    for row in np.flatnonzero(o.censored):
        # each branch lacks at least what the least stable eigenvalue lacks, and the
        # branches lack different amounts (their own eigenvalues, not all of them)
        assert np.all(o.branch_beyond[row] >= onset.beyond_mach[row] * (1 - 1e-12))
        assert np.ptp(o.branch_beyond[row]) > 1.0
        k = int(np.argmin(o.branch_beyond[row]))
        # two marches of other batch make-ups: the eigenvalues' round-off (1e-13 of
        # |lambda| <= 100 rad/s) over the rate (1.4 per Mach) is 1e-11 Mach
        assert o.branch_beyond[row, k] == pytest.approx(onset.beyond_mach[row], rel=1e-9)
        # the moved states' trajectories integrate in batches of other sizes: their
        # tolerance (1e-10) over the difference step (1e-4) is 1e-6 relative
        np.testing.assert_allclose(o.branch_beyond_gradient[row, k],
                                   onset.beyond_gradient[row], rtol=1e-5, atol=1e-8)
