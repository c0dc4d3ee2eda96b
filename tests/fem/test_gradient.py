"""Onset sensitivities dM*/dtheta (fem.flight.search.gradient) against central differences of
the onset itself, and NaN (never 0) where no crossing exists to differentiate."""

import numpy as np
import pytest

from fem.flight.ascent.parameters import Parameters
from fem.flight.definition.vehicle import default_vehicle
from fem.flight.search.onset import GRADIENT_NAMES, onset_mach

NOMINAL = {"stiffness_scale": 1.0, "normal_force_scale": 1.0, "nose_drag_scale": 1.0,
           "friction_scale": 1.0, "chamber_pressure": 7.0e6}


@pytest.fixture(scope="module")
def vehicle():
    return default_vehicle()


def perturbed(n: int, seed: int = 20261215) -> dict[str, np.ndarray]:
    """The default vehicle (row 0) and ``n - 1`` others, every parameter moved by a
    few percent (the spread of the default campaign)."""
    rng = np.random.default_rng(seed)
    values = {k: v * (1 + rng.normal(0, 0.05, n)) for k, v in NOMINAL.items()}
    for k, v in NOMINAL.items():
        values[k][0] = v
    return values


def test_gradients_match_central_differences_of_the_onset(vehicle):
    """Every parameter, default + 5 others, against a reference accurate to about 1e-6.

    Reference: ``(M*(theta + h) - M*(theta - h)) / 2h`` with ``h = 1e-3`` of the value:
    the onset moves by 1e-4 .. 1e-3 Mach, the central difference's truncation error is
    of order ``h^2`` relative (1e-6), and the onsets are located with ``tol = 1e-11``
    (bisection, then the secant step), 1e-7 of the smallest move. Each parameter's
    ``+h`` and ``-h`` samples are one batch: their trajectories share the integrator's
    steps. Measured here: at most 1.2e-6 for four parameters, so 2e-5 bounds them with
    room. The stiffness scale's gradient leaves out that the threshold
    ``sigma_tol = 1e-6 omega_1`` moves with it (module docstring): 4.4e-5, so 1e-4.
    A one-sided difference in Mach is 1.2e-4 off for all five, a one-sided one in the
    stiffness 1.6e-4, a step that ignores the chamber pressure's scale 1.8e-2.
    """
    n, h = 6, 1e-3
    values = perturbed(n)
    got = onset_mach(vehicle, Parameters(**values), gradient=True)
    assert got.has_gradient.all() and not got.censored.any()
    for j, name in enumerate(GRADIENT_NAMES):
        moved = {k: np.concatenate([v, v]) for k, v in values.items()}
        moved[name] = np.concatenate([values[name] * (1 + h), values[name] * (1 - h)])
        o = onset_mach(vehicle, Parameters(**moved), tol=1e-11)
        reference = (o.mach[:n] - o.mach[n:]) / (2 * h * values[name])
        rtol = 1e-4 if name == "stiffness_scale" else 2e-5
        np.testing.assert_allclose(got.gradient[:, j], reference, rtol=rtol, err_msg=name)
    # signs a reader can check: stiffer and larger normal force slope (the follower
    # load's lever) both raise the onset here, a higher chamber pressure lowers it
    assert (got.gradient[:, 0] > 0).all() and (got.gradient[:, -1] < 0).all()


def test_undefined_gradients_are_nan_and_flagged(vehicle):
    """Censored (no crossing below mach.max) and at-start (unstable already where the
    sweep starts) samples have no crossing to differentiate."""
    censored = onset_mach(vehicle, Parameters(), mach_max=0.9, gradient=True)
    assert censored.censored[0] and not censored.has_gradient[0]
    assert np.isnan(censored.gradient[0]).all()
    start = onset_mach(vehicle, Parameters(stiffness_scale=0.1), gradient=True)
    assert start.at_start[0] and np.isnan(start.gradient[0]).all()
    plain = onset_mach(vehicle, Parameters(), mach_max=0.9)
    assert plain.gradient is None and not plain.has_gradient.any()
    assert "gradient" in censored.as_dict() and "gradient" not in plain.as_dict()


def test_a_vehicle_paths_gradient_steps_by_its_own_magnitude(vehicle):
    """An absolute vehicle path of order 1e7 (stage 1's ``E/rho``, not a multiplier), the
    default vehicle and a 4 % stiffer stage: its ``dM*/dtheta`` against the central
    difference of the onset itself, ``h = 1e-3`` of the value, onsets located to 1e-11.
    The gradient's own step is relative (1e-4 of the value); one that ignored the
    magnitude would move ``E/rho`` by 1e-4 absolute, 4e-12 of itself, where the growth
    rate's difference is round-off. As for the stiffness scale, the threshold ``sigma_tol
    = 1e-6 omega_1`` moves with the stiffness and the gradient leaves that out (module
    docstring): a few 1e-5 relative, so 2e-4."""
    from fem.flight.ascent.variants import Variants

    path = "segments/stage 1/E_over_rho"
    stage = next(s for s in vehicle.spec.segments if s.name == "stage 1")
    e = stage.E_over_rho * np.array([1.0, 1.04])
    got = onset_mach(vehicle, Parameters(variants=Variants({path: e})), gradient=True)
    j = got.gradient_names.index(path)
    h = 1e-3
    moved = Parameters(variants=Variants({path: np.concatenate([e * (1 + h), e * (1 - h)])}))
    o = onset_mach(vehicle, moved, tol=1e-11)
    reference = (o.mach[:2] - o.mach[2:]) / (2 * h * e)
    assert np.all(np.abs(reference) * e > 1e-3)  # the onset moves: a real test of the step
    np.testing.assert_allclose(got.gradient[:, j], reference, rtol=2e-4)
