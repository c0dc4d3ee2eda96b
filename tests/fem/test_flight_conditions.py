"""The paper's flight conditions beyond the defaults: a trim angle of attack (eq 33's
cross-flow term and the c_z terms of eq 27) and a gravity turn (theta_g of eq 17),
each against a hand calculation; both off by default."""

import numpy as np
import pytest
import torch

from fem.flight.ascent.parameters import Parameters
from fem.flight.ascent.states import flight_system, trajectories
from fem.flight.ascent.trajectory import G0
from fem.flight.definition.spec import VehicleSpec
from fem.flight.definition.vehicle import Vehicle, default_vehicle
from fem.flight.search.onset import onset_mach
from lvstab.errors import InputError


def flying(**flight) -> Vehicle:
    data = default_vehicle().spec.model_dump()
    data["flight"].update(flight)
    return Vehicle(VehicleSpec.model_validate(data))


def test_both_are_off_by_default():
    f = default_vehicle().spec.flight
    assert f.alpha0_deg == 0 and f.trajectory == "vertical"
    s = trajectories(default_vehicle(), Parameters()).at_mach(np.array([1.0]))
    assert s.theta_g[0, 0] == 0


def test_the_cross_flow_slope_is_eq_33_differentiated_at_the_trim_angle():
    """``d/dalpha (eta C_dn alpha |alpha| d(x)) = 2 eta C_dn |alpha0| d(x)`` added to the
    slender-body ``2 dS/dx``: on the cylinder (zero slender-body slope) by hand,
    ``4 eta C_dn alpha0 r`` with eta = 0.68, C_dn = 1.2 and the stage's thin-walled
    radius ``r = sqrt(2 I2/A) = sqrt(2 0.9744)`` m, at 2 degrees."""
    v, level = flying(alpha0_deg=2.0), default_vehicle()
    x = v.mesh.x_quad
    on_cylinder = (x > 10.0) & (x < 30.0)
    hand = 4 * 0.68 * 1.2 * np.radians(2.0) * np.sqrt(2 * 0.9744)
    np.testing.assert_allclose(v.aero_slope()[on_cylinder], hand, rtol=1e-12)
    assert np.all(level.aero_slope()[on_cylinder] == 0)
    # on the cone: the same cross-flow term on top of the slender-body one
    cone = x < 2.4
    r = np.interp(x[cone], np.concatenate([[0.0], v.element_centres]),
                  np.concatenate([[0.0], v.element_radii]))
    np.testing.assert_allclose(v.aero_slope()[cone] - level.aero_slope()[cone],
                               4 * 0.68 * 1.2 * np.radians(2.0) * r, rtol=1e-12)


@pytest.mark.parametrize(("term", "ratio"), [
    ("C_1", "cos"), ("C_2", "cos"), ("K_I", "cos2"), ("K_a1", "cos"), ("K_a2", "cos"),
    ("K_A", "one")])
def test_the_velocity_terms_take_the_axis_speed_and_K_A_the_whole(term, ratio):
    """Eq 27 at a trim angle: ``c_x = c cos(alpha0)`` in the gyroscopic, rotary and
    acceleration terms, ``c_x^2 + c_z^2 = c^2`` in ``K_A``: each term's matrix at 4
    degrees is the level one's times ``cos``, ``cos^2`` or 1, by hand."""
    a = np.radians(4.0)
    factor = {"cos": np.cos(a), "cos2": np.cos(a) ** 2, "one": 1.0}[ratio]
    out = []
    for v in (default_vehicle(), flying(alpha0_deg=4.0)):
        p = Parameters().resolved(v.chamber_pressure)
        batch = flight_system(v, p, np.array([1.5]), trajectories(v, p), terms={"M_T", term})
        m = batch.system.matrices()
        out.append(m.C if term.startswith("C") else m.K)
    # entries that cancel to round-off in the sum over elements: atol of the largest
    torch.testing.assert_close(out[1], factor * out[0], rtol=1e-12,
                               atol=1e-13 * float(out[0].abs().max()))


def test_reduced_parts_sum_to_the_assembly_at_a_trim_angle():
    """The onset kernel's parts (K_I apart from K_A, c_x in the weights, the cross-flow
    slope in the aerodynamic parts) against the projected assembly, to round-off."""
    from tests.fem.test_reduced_flight import assert_parts_sum

    v = flying(alpha0_deg=3.0)
    p = Parameters(stiffness_scale=np.array([0.97, 1.04])).resolved(v.chamber_pressure)
    assert_parts_sum(v, p, np.linspace(0.0, 2.7, 5), max_mach=2.8)


def test_the_onset_is_even_in_the_trim_angle():
    """A symmetric vehicle trimmed at ``-a`` is the one at ``+a`` seen from the other
    side: the cross flow's ``alpha |alpha|`` (eq 33 writes ``alpha^2``, for
    ``alpha >= 0``) gives the same normal force slope, the c_x and c_z terms are even.
    All six trims in one batch (per-sample vehicles); the same onset to the kernel's
    bisection tolerance (1e-6 Mach) and the slope the same to round-off."""
    from fem.flight.ascent.variants import Variants

    v = default_vehicle()
    angles = np.array([1.0, 2.0, 5.0])
    for a in angles:
        np.testing.assert_allclose(flying(alpha0_deg=-a).aero_slope(),
                                   flying(alpha0_deg=a).aero_slope(), rtol=1e-15, atol=0)
    trims = Variants({"flight/alpha0_deg": np.concatenate([angles, -angles])})
    o = onset_mach(v, Parameters(variants=trims))
    assert np.all(o.status == "ok") and not np.any(o.censored)
    np.testing.assert_allclose(o.mach[3:], o.mach[:3], atol=1e-6)
    assert len(set(np.round(o.mach[:3], 3))) == 3  # each trim its own onset


def test_the_onset_gradient_in_the_trim_angle_is_undefined_at_zero():
    """Even with a kink at zero: no slope there (NaN, as for every undefined gradient);
    away from zero a slope that a central difference of the onsets confirms."""
    from fem.flight.ascent.variants import Variants
    from fem.flight.search.gradient import KINKED_AT_ZERO

    name = KINKED_AT_ZERO[0]
    v = default_vehicle()
    o = onset_mach(v, Parameters(variants=Variants({name: np.array([0.0, 2.0])})),
                   gradient=True)
    column = o.gradient[:, list(o.gradient_names).index(name)]
    assert np.isnan(column[0])
    h = 0.05  # degrees: the onset's bisection error (1e-6) is 1e-5 of this difference
    moved = onset_mach(v, Parameters(variants=Variants({name: np.array([2 - h, 2 + h])})))
    assert column[1] == pytest.approx((moved.mach[1] - moved.mach[0]) / (2 * h), rel=2e-2)
    assert abs(column[1]) > 1e-3  # a slope worth the name


def test_a_trim_angle_moves_the_onset_and_reduced_meets_full():
    level = onset_mach(default_vehicle(), Parameters()).mach[0]
    trimmed = {m: onset_mach(flying(alpha0_deg=3.0), Parameters(), method=m).mach[0]
               for m in ("reduced", "full")}
    assert trimmed["reduced"] == pytest.approx(trimmed["full"], abs=1e-4)  # as level
    assert abs(trimmed["full"] - level) > 1e-2


def test_a_gravity_turn_follows_its_equations_by_hand():
    """Vertical to 50 m/s, then ``gamma' = g sin(gamma) / c``, ``h' = c cos(gamma)``,
    ``cdot = (f_t - f_s - p_x l) / m - g cos(gamma)`` (theta_g = gamma): central
    differences between states 1e-3 Mach apart (truncation ~1e-7 relative) against
    the right-hand sides from the states' own thrust, drag and mass."""
    v = flying(gravity=True, trajectory="gravity_turn", pitch_over_speed=50.0,
               pitch_over_deg=2.0)
    traj = trajectories(v, Parameters())
    early = traj.at_mach(np.array([0.05, 0.14]))  # 17 and 48 m/s: still vertical
    assert np.all(early.theta_g == 0)
    vertical = trajectories(flying(gravity=True), Parameters()).at_mach(np.array([0.05, 0.14]))
    np.testing.assert_allclose(early.altitude, vertical.altitude, rtol=1e-9)
    m0, dm = 1.2, 1e-3
    s = traj.at_mach(np.array([m0 - dm, m0, m0 + dm]))
    dt = s.time[0, 2] - s.time[0, 0]
    gamma, c = s.theta_g[0, 1], s.speed[0, 1]
    assert np.degrees(gamma) > 2.0
    assert (s.theta_g[0, 2] - s.theta_g[0, 0]) / dt == pytest.approx(G0 * np.sin(gamma) / c,
                                                                     rel=1e-5)
    assert (s.altitude[0, 2] - s.altitude[0, 0]) / dt == pytest.approx(c * np.cos(gamma),
                                                                       rel=1e-5)
    length = v.mesh.length
    hand = ((s.thrust[0, 1] - s.nose_drag[0, 1] - s.friction_per_length[0, 1] * length)
            / s.mass[0, 1] - G0 * np.cos(gamma))
    assert s.acceleration[0, 1] == pytest.approx(hand, rel=1e-12)
    assert s.sensed_acceleration[0, 1] == pytest.approx(hand + G0 * np.cos(gamma), rel=1e-12)
    # it flies, and its onset is found like any other
    assert onset_mach(v, Parameters()).status[0] == "ok"


def test_the_turn_starts_at_the_pitch_over_angle_in_degrees():
    """From the kick at 50 m/s the angle obeys ``d ln tan(gamma / 2) / dc = g / (c cdot)``
    (``gamma' = g sin(gamma) / c`` in time): integrated here by the trapezoid rule over
    the states' own accelerations (4001 states to Mach 1.2, 0.1 m/s apart: truncation
    below 1e-8), from ``gamma_0`` = 2 degrees, it gives the states' angle everywhere
    after the kick to the integrator's tolerance (1e-10; 1e-6 allowed for the first
    step from the kick, taken with the rate at its end)."""
    v = flying(gravity=True, trajectory="gravity_turn", pitch_over_speed=50.0,
               pitch_over_deg=2.0)
    s = trajectories(v, Parameters()).at_mach(np.linspace(0.14, 1.2, 4001))
    after = s.speed[0] > 50.0
    c, cdot, gamma = s.speed[0, after], s.acceleration[0, after], s.theta_g[0, after]
    rate = G0 / (c * cdot)
    integral = rate[0] * (c[0] - 50.0) + np.concatenate(
        [[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(c))])
    hand = 2 * np.arctan(np.tan(np.radians(2.0) / 2) * np.exp(integral))
    np.testing.assert_allclose(gamma, hand, rtol=1e-6)

def test_a_gravity_turn_needs_gravity():
    with pytest.raises(ValueError, match="gravity_turn needs gravity: true"):
        flying(trajectory="gravity_turn")
    with pytest.raises(InputError, match="share their pitch-over"):
        from fem.flight.ascent.variants import resolve

        resolve(default_vehicle().spec, "flight/pitch_over_deg")


def test_a_trim_angle_on_a_gravity_turn_is_refused_not_combined():
    """At a trim angle the turn gains ``(f_t sin alpha0 + N(alpha0)) / (m c)`` and gravity
    meets the axis at ``gamma + alpha0``: not modelled, so refused in the vehicle file,
    by a campaign path on such a vehicle, and never combined silently."""
    with pytest.raises(ValueError, match="alpha0_deg: a trim angle with trajectory: "
                                         "gravity_turn is not modelled"):
        flying(gravity=True, trajectory="gravity_turn", alpha0_deg=2.0)
    from lvstab.schema import validate
    from workflows.campaigns.config import CampaignConfig

    turn = flying(gravity=True, trajectory="gravity_turn").spec.model_dump(mode="json")
    config = validate(CampaignConfig, {"parameters": {"flight/alpha0_deg": {
        "dist": "uniform", "low": 0.0, "high": 2.0}}})
    with pytest.raises(InputError, match="flight/alpha0_deg: a trim angle with the vehicle's "
                                         "gravity_turn is not modelled"):
        config.bound(turn)
