import numpy as np
import pytest

from fem.flight.ascent.parameters import Parameters
from fem.flight.definition.vehicle import default_vehicle
from fem.flight.search.onset import onset_mach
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
    from fem.flight.ascent.states import flight_system, trajectories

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


def test_stiffer_vehicle_goes_unstable_later(vehicle):
    o = onset_mach(vehicle, Parameters(stiffness_scale=np.array([0.9, 1.0, 1.1])))
    assert o.mach[0] < o.mach[1] < o.mach[2]


def test_censored_below_the_onset(vehicle):
    o = onset_mach(vehicle, Parameters(), mach_max=0.9)
    assert o.censored[0] and o.mach[0] == pytest.approx(0.9) and o.type[0] is None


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
