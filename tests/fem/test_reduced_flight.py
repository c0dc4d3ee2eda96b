"""The onset kernel's reduced flight states (sums of fixed parts) against the assembler."""

import numpy as np
import pytest
import torch

from fem.assembly import Properties
from fem.eigen import ReducedBasis, near_axis_correction, sort_by_modulus, state_matrix
from fem.flight.ascent.parameters import Parameters
from fem.flight.ascent.reduced import ReducedFlight
from fem.flight.ascent.states import flight_system, trajectories
from fem.flight.definition.vehicle import default_vehicle

FORMS = ["paper", "consistent-loads", "body-frame", {"velocity_terms": "reversed"}]


@pytest.fixture(scope="module")
def states(request):
    rng = np.random.default_rng(7)
    n = 3
    return Parameters(stiffness_scale=rng.normal(1, 0.05, n),
                      normal_force_scale=rng.normal(1, 0.1, n),
                      nose_drag_scale=rng.normal(1, 0.1, n), friction_scale=rng.normal(1, 0.1, n),
                      chamber_pressure=rng.normal(7e6, 2.45e5, n))


def assert_parts_sum(v, p, mach: np.ndarray, max_mach: float):
    """The reduced route's weighted parts in a 16-mode basis against the projection of
    ``flight_system``'s matrices at ``mach``, to round-off; returns the flight batch."""
    basis = ReducedBasis.of_beam(v.mesh, Properties.of_mesh(v.mesh), 16)
    flight = ReducedFlight(v, basis)
    batch = flight_system(v, p, mach, trajectories(v, p, max_mach=max_mach))
    want = batch.system.project(basis.Phi)
    got = flight.matrices(flight.weights(batch.state, p.stiffness_scale, p.normal_force_scale))
    for X in "MCK":
        a, b = getattr(want, X), getattr(got, X)
        assert float((a - b).abs().max() / a.abs().max()) < 1e-13, X
    return batch


@pytest.mark.parametrize("form", FORMS)
def test_parts_sum_to_the_projected_assembly(states, form):
    """Every term, every model form, perturbed parameters, Mach 0 to 2.7: the weighted
    sum of the parts' projections equals the projection of flight_system's matrices to
    round-off (the sums run over ~20 terms of magnitudes up to 1e4 times the result's)."""
    v = default_vehicle().with_model(form)
    basis = ReducedBasis.of_beam(v.mesh, Properties.of_mesh(v.mesh), 16)
    flight = ReducedFlight(v, basis)
    p = states.resolved(v.chamber_pressure)
    traj = trajectories(v, p, max_mach=2.8)
    batch = flight_system(v, p, np.linspace(0.0, 2.7, 6), traj)
    want = batch.system.project(basis.Phi)
    w = flight.weights(batch.state, p.stiffness_scale, p.normal_force_scale)
    got = flight.matrices(w)
    for X in "MCK":
        a, b = getattr(want, X), getattr(got, X)
        assert float((a - b).abs().max() / a.abs().max()) < 1e-13, X
    # the correction of the eigenvalues near the axis is the element-level one
    values = sort_by_modulus(torch.linalg.eigvals(state_matrix(got)))
    near = near_axis_correction(got, flight.coupling(w), values, n_rigid=2, band=1e-2)
    full = basis.solve(batch.system, count=basis.k)
    done = torch.isfinite(near.error)
    # corrected: the eigenvalues within the band of the axis (and their conjugates), past
    # the four rigid-body ones
    band = (values.real > -1e-2 * values.abs())
    band[:, :4] = False
    assert torch.equal(done[:, 4:], band[:, 4:]) and int(done.sum()) >= 12
    assert float((near.corrected[done] - full.corrected[done]).abs().max()
                 / full.corrected[done].abs().max()) < 1e-9


def test_sums_do_not_depend_on_the_batch(states):
    """A state's reduced matrices are the same numbers alone or among others (the onset
    kernel's results must not depend on how samples are chunked)."""
    v = default_vehicle()
    flight = ReducedFlight(v, ReducedBasis.of_beam(v.mesh, Properties.of_mesh(v.mesh), 16))
    p = states.resolved(v.chamber_pressure)
    state = trajectories(v, p).at_mach(np.linspace(0.1, 2.5, 40))
    w = flight.weights(state, p.stiffness_scale, p.normal_force_scale)
    together = flight.matrices(w)
    for rows in (slice(0, 1), slice(7, 20), slice(33, 40)):
        alone = flight.matrices(w[rows])
        for X in "MCK":
            assert torch.equal(getattr(alone, X), getattr(together, X)[rows])
