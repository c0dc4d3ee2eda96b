"""The onset search's bisection (fem.flight.search.bisection): every bracket narrowed to the
tolerance before the secant step locates the crossing inside it."""

import numpy as np
import pytest

from fem.flight.ascent.parameters import Parameters
from fem.flight.definition.vehicle import default_vehicle
from fem.flight.search.onset import onset_mach

PERTURBED = Parameters(stiffness_scale=np.array([0.85, 1.08, 0.95]),
                       normal_force_scale=np.array([1.2, 0.85, 1.1]),
                       nose_drag_scale=np.array([0.85, 1.15, 1.1]),
                       friction_scale=np.array([1.2, 0.8, 1.1]),
                       chamber_pressure=np.array([7.3e6, 6.8e6, 7.2e6]))


@pytest.fixture(scope="module")
def vehicle():
    return default_vehicle()


def test_each_onset_is_located_to_the_tolerance(vehicle):
    """The spec's contract: the crossing bracketed to 1e-3 Mach or better (four halvings
    of the 0.01 grid step give 6.25e-4), a secant step inside it; nothing to locate at the
    start or when censored."""
    o = onset_mach(vehicle, PERTURBED)
    assert np.all((o.width > 0) & (o.width <= 1e-3))
    assert onset_mach(vehicle, Parameters(), tol=1e-5).width[0] <= 1e-5
    assert onset_mach(vehicle, Parameters(), mach_min=1.2).width[0] == 0
