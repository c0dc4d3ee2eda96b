"""The frozen-time assumption measured (fem.flight.transient.quasi_static): the open
loop's first bending mode in time against its frozen onset."""

import numpy as np
import pytest

from fem.flight.ascent.parameters import Parameters
from fem.flight.definition.vehicle import load_vehicle
from fem.flight.search.onset import onset_mach
from fem.flight.transient.quasi_static import flutter_in_time

pytestmark = pytest.mark.xdist_group("control")


def test_the_flutter_grows_in_time_after_its_frozen_onset():
    """The default vehicle's open loop (six modes): the onset is the search's of the
    same model; the amplitude has grown by e only after it, and the frozen rates'
    integral predicts a Mach number after it too; the two agree to a tenth of a Mach
    (what docs/model.md reports) and the vehicle never grows by e before the onset."""
    vehicle = load_vehicle("default")
    r = flutter_in_time(vehicle)
    onset = onset_mach(vehicle, Parameters(), k=6, loop=False)
    assert r["onset"] == pytest.approx(float(onset.mach[0]), abs=1e-12)
    assert r["onset"] == pytest.approx(1.053, abs=2e-3)  # the paper's vehicle's onset
    assert r["onset"] < r["predicted_mach"] and r["onset"] < r["e_fold_mach"]
    assert abs(r["e_fold_mach"] - r["predicted_mach"]) < 0.1
    assert r["onset_time"] < r["e_fold_time"] < 4.2 and np.isfinite(r["predicted_time"])
