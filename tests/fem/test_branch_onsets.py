"""Each bending branch's own onset (``onset_mach(..., branches=B)``): the limit states
``g_k = onset_k - m_req`` of a system ``g = min_k g_k``."""

import numpy as np
import pytest

from fem.flight.ascent.parameters import Parameters
from fem.flight.ascent.states import trajectories
from fem.flight.definition.vehicle import default_vehicle
from fem.flight.search.onset import onset_mach
from fem.flight.search.solver import Solver
from fem.tracking import track
from lvstab.errors import InputError

# a soft, hard-pushed vehicle: bending mode 1 flutters near the start, mode 2 near Mach 2.1
# (on the default vehicle mode 2 stays stable to burnout); then the default one
PARAMS = Parameters(chamber_pressure=np.array([14e6, 7e6, 28e6]),
                    stiffness_scale=np.array([0.5, 1.0, 0.5]))


@pytest.fixture(scope="module")
def vehicle():
    return default_vehicle()


@pytest.fixture(scope="module")
def both(vehicle):
    return onset_mach(vehicle, PARAMS), onset_mach(vehicle, PARAMS, branches=3)


def test_the_lowest_onset_is_unchanged_and_the_least_of_the_branches(both):
    """The march goes on past the first instability, but the onset it reports is the
    same (the same brackets, bisected in a larger batch: round-off of the secant step,
    far below the 1e-3 tolerance); where the lowest onset is a crossing it is the
    least of the branches' onsets."""
    plain, branches = both
    np.testing.assert_allclose(branches.mach, plain.mach, atol=1e-9)
    np.testing.assert_array_equal(branches.branch, plain.branch)
    assert branches.branch_mach.shape == (3, 3)
    lowest = np.min(branches.branch_mach, axis=1)
    np.testing.assert_allclose(lowest, branches.mach, atol=1e-9)
    k = branches.branch - 1
    np.testing.assert_allclose(branches.branch_mach[np.arange(3), k], branches.mach, atol=1e-9)


def test_each_branch_onset_agrees_with_one_dense_sweep(vehicle, both):
    """The reference: one dense sweep (step 0.0025) of the same solver, every branch
    followed by :func:`fem.tracking.track` and labelled at the start; branch k's onset
    is the first grid point at which one of its eigenvalues is unstable. The kernel
    locates to 1e-3 within a bracket that contains the crossing, the reference's grid
    to 0.0025: they agree within the sum."""
    _, o = both
    step = 0.0025
    for row in range(PARAMS.size):
        p = PARAMS.take([row]).resolved(vehicle.chamber_pressure)
        traj = trajectories(vehicle, p, max_mach=2.8)
        solver = Solver(vehicle)
        end = float(o.end_mach[row])
        grid = np.append(np.arange(0.05, end, step), end)
        sweep = track(lambda m, p=p, traj=traj, solver=solver:
                      solver(p, traj, np.zeros(m.size, dtype=int), m),
                      grid, n_rigid=2, watch=6)
        unstable = sweep.unstable() & ~sweep.rigid
        for k in (1, 2, 3):
            points = np.flatnonzero(unstable[:, sweep.mode == k].any(axis=1))
            if points.size == 0:
                assert o.branch_censored[row, k - 1]
                assert o.branch_mach[row, k - 1] == end
                continue
            assert not o.branch_censored[row, k - 1]
            reference = sweep.params[points[0]]
            assert o.branch_mach[row, k - 1] == pytest.approx(reference, abs=step + 1e-3)
    # the constructed case has a second branch going unstable inside the sweep
    assert not o.branch_censored[0, 1] and o.branch_mach[0, 1] > o.branch_mach[0, 0] + 0.5


def test_a_branch_unstable_at_the_start_and_the_dictionary(both):
    """At 28 MPa and half the stiffness bending mode 1 flutters from the sweep's start
    (its onset: the start), mode 2 later; ``as_dict`` lists every branch."""
    _, o = both
    assert o.at_start[2] and o.branch_mach[2, 0] == 0.05
    assert not o.branch_censored[2, 1] and o.branch_mach[2, 1] > 0.5
    d = o.as_dict(1)
    assert [b["mode"] for b in d["branches"]] == [1, 2, 3]
    assert d["branches"][0]["mach"] == pytest.approx(d["mach"], abs=1e-9)
    assert d["branches"][1]["censored"]


def test_branch_gradients_are_each_branch_own(vehicle):
    """``dM_k/dtheta`` by the implicit function theorem on branch k's crossing, against
    a central difference of the branch's onset in the stiffness scale (step 1e-3: the
    onset is located to 1e-3 Mach by bisection, but the secant step makes it smooth
    to about 1e-6; the difference's truncation error is of order 1e-6 relative)."""
    p = PARAMS.take([0])
    o = onset_mach(vehicle, p, branches=2, gradient=True)
    assert o.branch_gradient.shape == (1, 2, len(o.gradient_names))
    j = o.gradient_names.index("stiffness_scale")
    np.testing.assert_allclose(o.branch_gradient[0, 0], o.gradient[0], rtol=1e-6)
    h = 1e-3
    moved = Parameters(chamber_pressure=np.array([14e6, 14e6]),
                       stiffness_scale=np.array([0.5 + h, 0.5 - h]))
    m = onset_mach(vehicle, moved, branches=2, tol=1e-6)
    difference = (m.branch_mach[0, 1] - m.branch_mach[1, 1]) / (2 * h)
    assert o.branch_gradient[0, 1, j] == pytest.approx(difference, rel=2e-2)
    assert o.branch_gradient[0, 1, j] > 0  # stiffer: later


def test_branches_out_of_range_are_refused(vehicle):
    with pytest.raises(InputError, match="branches: expected an integer from 0 to 6"):
        onset_mach(vehicle, PARAMS, branches=7)


def test_a_coalescence_flutter_is_the_lower_modes_branch():
    """The assignment rule on its own: bending modes 1 and 2 (columns: each pair's upper
    and lower eigenvalue) approach, meet at ``15i`` and split into a growing and a
    decaying pair; which column carries the growing one is round-off (here mode 2's).
    The flutter is branch 1's (the lower of the coalesced modes, as the onset reports
    it), its bracket is the step into the coalescence, and mode 2 gets no onset of its
    own from it."""
    from fem.flight.search.branch_onsets import record_branches
    from fem.flight.search.march import March

    march = March.__new__(March)
    march.rigid = np.zeros((1, 4), dtype=bool)
    march.mode = np.array([[1, 1, 2, 2]])
    march.omega1 = np.array([10.0])
    march.grid = np.array([[0.0, 0.1, 0.2]])
    march.branches, march.branch_brackets, march.assigned = 2, [{}], None
    ordered = np.array([[[-0.1 + 10j, -0.1 - 10j, -0.1 + 20j, -0.1 - 20j],
                         [-0.1 + 14j, -0.1 - 14j, -0.1 + 16j, -0.1 - 16j],
                         [-0.5 + 15j, -0.5 - 15j, 0.5 + 15j, 0.5 - 15j]]])
    record_branches(march, np.array([0]), 0, ordered, ordered[:, 0])
    found = march.branch_brackets[0]
    assert set(found) == {1}
    b = found[1]
    assert (b.left, b.right) == (0.1, 0.2) and not b.at_start
    assert b.elastic.tolist() == [True, True, True, True]  # both coalesced modes' columns


def test_a_solve_failing_past_the_onset_loses_only_the_branches_not_found(vehicle,
                                                                         monkeypatch):
    """Marching on for the branches can meet a solve that fails (here: every solve
    above Mach 1.6). The onsets found before stand, as the march without ``branches``
    (which stopped there) reports them; a branch not found by then is unknown (NaN, not
    censored), never safe; the sample is not failed."""
    from lvstab.errors import LvstabError

    plain = onset_mach(vehicle, PARAMS.take([0, 1]))
    original = Solver.__call__

    def failing(self, params, trajectory, rows, mach, chunk=2048):
        if np.max(mach) > 1.6:
            raise LvstabError("the solve failed")
        return original(self, params, trajectory, rows, mach, chunk)

    monkeypatch.setattr(Solver, "__call__", failing)
    o = onset_mach(vehicle, PARAMS.take([0, 1]), branches=2)
    assert list(o.status) == ["ok", "ok"]
    np.testing.assert_allclose(o.mach, plain.mach, atol=1e-9)
    np.testing.assert_allclose(o.branch_mach[:, 0], plain.mach, atol=1e-9)
    assert np.isnan(o.branch_mach[:, 1]).all() and not o.branch_censored.any()
