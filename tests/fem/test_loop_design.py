"""Many loop designs on one frozen plant (fem.flight.studies.loop_design): the cheap
route against the full route (each design's vehicle file written and its margins
computed from scratch), and the lead filter against its transfer function."""

import numpy as np
import pytest
import torch

from fem.flight.ascent.parameters import Parameters
from fem.flight.ascent.variants import Variants
from fem.flight.definition.control_spec import FilterSpec
from fem.flight.definition.vehicle import load_vehicle
from fem.flight.loop.trajectory_margins import MARGINS
from fem.flight.studies.loop_design import FrozenPlant, full_margins, is_law_path

pytestmark = pytest.mark.xdist_group("control")

DESIGNS = [{}, {"control/design/factor": 1.5, "control/actuator/zeta": 0.5},
           {"control/design/zeta_c": 0.7, "control/gain_scale": 1.2, "control/delay": 0.004}]


def samples(n: int = 3) -> Parameters:
    """``n`` samples, each with its own stiffness, gyro station and actuator bandwidth
    (a number of the law that the samples vary: each state reads its own sample's)."""
    rng = np.random.default_rng(1)
    return Parameters(stiffness_scale=rng.normal(1, 0.05, n),
                      variants=Variants(values={"control/rate_gyro": rng.normal(14, 1, n),
                                                "control/actuator/omega":
                                                    rng.normal(50, 8, n)}))


def difference(a, b) -> float:
    """The largest difference of any margin where both have it; both must have the
    same crossovers."""
    worst = 0.0
    for name in (*MARGINS, "bending_margin", "delay_margin", "disk_margin",
                 "bending_peak_db"):
        x, y = a.shaped(name), b.shaped(name)
        assert (np.isfinite(x) == np.isfinite(y)).all(), name
        both = np.isfinite(x) & np.isfinite(y)
        worst = max(worst, float(np.abs(x[both] - y[both]).max(initial=0.0)))
    return worst


def test_the_frozen_plant_gives_each_designs_margins_as_the_full_route():
    """Three laws (the vehicle's own; a faster schedule with another actuator damping;
    another damping, gain and a delay) on three samples with their own gyro station and
    actuator bandwidth: the
    margins from the frozen plant are the full route's (the design written into the
    vehicle file, the vehicle built, its margins from scratch) to round-off (1e-9 dB or
    degree: the same operations, or the modal sum formed once), the closed loops'
    stability the same; and the designs do differ (the check can fail)."""
    v = load_vehicle("default-controlled")
    p = samples()
    plant = FrozenPlant.of_vehicle(v, p, points=6)
    results = []
    for values in DESIGNS:
        cheap = plant.margins(values)
        full = full_margins(v, p, values, points=6)
        assert difference(cheap, full) < 1e-9
        assert (cheap.closed_loop_stable == full.closed_loop_stable).all()
        results.append(cheap)
    phase = [r.shaped("rigid_phase_margin_deg") for r in results]
    assert np.abs(phase[0] - phase[1]).max() > 1.0 and np.abs(phase[0] - phase[2]).max() > 1.0


def test_a_design_that_adds_a_filter_is_the_full_routes_with_it():
    """A lead filter added by the design (a structural choice): the frozen plant with
    the design's control block against the vehicle file that holds the filter."""
    from fem.flight.ascent.variants import with_values

    v = load_vehicle("default-controlled")
    p = samples(2)
    plant = FrozenPlant.of_vehicle(v, p, points=5)
    lead = FilterSpec(type="lead", omega_zero=20.0, omega_pole=60.0)
    control = v.spec.control.model_copy(update={"filters": [lead]})
    cheap = plant.margins({"control/filters/0/omega_pole": 80.0}, control)
    designed = type(v)(v.spec.model_copy(update={"control": control}))
    full = full_margins(with_values(designed, {"control/filters/0/omega_pole": 80.0}), p, {},
                        points=5)
    assert difference(cheap, full) < 1e-9


def test_the_lead_filter_is_its_transfer_function():
    """``(s / omega_zero + 1) / (s / omega_pole + 1)`` at points of the axis, written
    out (1e-14 relative: a few products), unit gain at zero frequency and its most lead
    ``asin((p - z) / (p + z))`` at ``sqrt(z p)``."""
    from fem.flight.loop.law import sections_of

    v = load_vehicle("default-controlled")
    lead = FilterSpec(type="lead", omega_zero=10.0, omega_pole=90.0)
    control = v.spec.control.model_copy(update={"filters": [lead]})
    plant = FrozenPlant.of_vehicle(v, Parameters(), points=2)
    law = plant.law({}, control)
    b1, b0, a0 = sections_of(law)[0]
    s = 1j * np.array([0.0, 3.0, 30.0, 300.0])
    got = (b1[0] * s + b0[0]) / (s + a0[0])
    np.testing.assert_allclose(got, (s / 10 + 1) / (s / 90 + 1), rtol=1e-14)
    at = 1j * np.sqrt(10 * 90)
    phase = np.angle((b1[0] * at + b0[0]) / (at + a0[0]))
    assert phase == pytest.approx(np.arcsin(80 / 100), rel=1e-12)
    with pytest.raises(ValueError, match="omega_zero and omega_pole"):
        FilterSpec(type="lead", omega_zero=10.0)


def test_the_law_paths_are_the_numbers_that_leave_the_plant():
    assert all(is_law_path(p) for p in ("control/gains/K_p", "control/design/factor",
                                        "control/filters/0/omega", "control/gain_scale",
                                        "control/actuator/omega", "control/delay"))
    assert not any(is_law_path(p) for p in ("control/rate_gyro", "control/gimbal_station",
                                            "control/engine/mass", "tanks/t/damping",
                                            "control/gain_scaled"))


def test_the_plants_modal_sum_is_kept_and_read_back():
    """The structure's part on the margins' grid is formed once and a law's response is
    its weights, filters and actuator times it: the same ``L`` as the sum formed anew
    (to round-off) on the grid, and off the grid the sum is formed as before."""
    from fem.flight.loop.control import assemble
    from fem.flight.loop.margins import frequency_grid

    v = load_vehicle("default-controlled")
    plant = FrozenPlant.of_vehicle(v, samples(2), points=3)
    parts = assemble(plant.law({"control/design/factor": 1.4}), plant.m, plant.readings)
    kept = plant.modal.with_parts(parts)
    omega = torch.as_tensor(frequency_grid(kept))
    fresh = type(kept)(kept.poles, kept.r0, kept.r2, parts, kept.kinds)
    np.testing.assert_allclose(kept.on_axis(omega).numpy(), fresh.on_axis(omega).numpy(),
                               rtol=1e-12, atol=0)
    off = omega * 1.001
    np.testing.assert_allclose(kept.on_axis(off).numpy(), fresh.on_axis(off).numpy(),
                               rtol=1e-12)
