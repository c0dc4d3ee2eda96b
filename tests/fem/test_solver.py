"""The kernel's solver (fem.flight.search.solver): the reduced route with its truncation
correction against the full model, on perturbed samples and in the limit of the
onset."""

import numpy as np
import pytest

from fem.flight.ascent.parameters import Parameters
from fem.flight.definition.vehicle import default_vehicle
from fem.flight.search.onset import onset_mach


@pytest.fixture(scope="module")
def vehicle():
    return default_vehicle()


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
