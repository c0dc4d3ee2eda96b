"""Model-form presets and switches (spec section 4): what each switches, and the
rigid body's response to the thrust split against analytic references."""

import numpy as np
import pytest

from fem.flight.ascent.parameters import Parameters
from fem.flight.ascent.states import axial_force, flight_system, trajectories
from fem.flight.definition.model_form import (
    ODD_IN_SPEED,
    PRESETS,
    VELOCITY_TERMS,
    ModelForm,
    model_form,
)
from fem.flight.definition.vehicle import default_vehicle
from fem.flight.studies.checks import (
    pitch_inertia,
    rigid_body,
    rigid_eigenvalues,
    rigid_pitch_limit,
)
from fem.terms import ALL_TERMS
from lvstab.errors import InputError


def test_presets_are_the_documented_switches():
    assert model_form(None).switches == PRESETS["paper"]
    body = model_form("body-frame")
    assert body.consistent_thrust and body.negated == frozenset()
    assert set(body.terms()) == set(ALL_TERMS) - {*VELOCITY_TERMS, "C_rho"}
    reversed_ = model_form({"preset": "paper", "velocity_terms": "reversed"})
    assert reversed_.negated == frozenset(ODD_IN_SPEED) and set(reversed_.terms()) == set(ALL_TERMS)
    assert reversed_.name == "paper (velocity_terms=reversed)"
    assert model_form({"mass_rate_damping": "off"}).terms() == tuple(
        t for t in ALL_TERMS if t != "C_rho")


@pytest.mark.parametrize(("value", "message"), [
    ("newton", "model: expected a preset among paper, consistent-loads, body-frame, got 'newton'"),
    ({"velocity_terms": "backwards"}, "model: velocity_terms: Input should be 'paper', "
                                      "'reversed' or 'off'"),
    ({"thrust": "consistent"}, "model: unknown key 'thrust'; allowed: preset, thrust_split"),
])
def test_unknown_presets_and_switches_name_the_allowed_values(value, message):
    with pytest.raises(InputError, match=message):
        model_form(value)


def test_a_vehicle_file_names_its_model_form():
    spec = default_vehicle().spec.model_dump()
    from fem.flight.definition.vehicle import VehicleSpec

    for value, expected in (("consistent-loads", "consistent-loads"),
                            ({"preset": "body-frame"}, "body-frame")):
        assert VehicleSpec.model_validate({**spec, "model": value}).model.preset == expected


def test_consistent_split_moves_p_c_a_c_from_the_tail_to_the_motor_front():
    """The follower forces of the two splits sum to the same thrust; the consistent
    one's tail force equals P(l-), the axial force just ahead of the tail."""
    v = default_vehicle()
    p = Parameters().resolved(v.chamber_pressure)
    traj = trajectories(v, p)
    paper = flight_system(v, p, np.array([0.5]), traj).loads
    consistent = flight_system(v.with_model("consistent-loads"), p, np.array([0.5]), traj).loads
    closure = float(traj.at_mach(np.array([0.5])).chamber_pressure[0, 0]) * v.port_area
    assert float(paper.thrust[0]) == pytest.approx(
        float(consistent.thrust[0] + consistent.interior_follower[0]), rel=1e-14)
    assert float(consistent.interior_follower[0]) == pytest.approx(closure, rel=1e-14)
    assert consistent.interior_node == v.motor_front_node
    state = traj.at_mach(np.array([0.5]))
    tail = axial_force(v, state, np.array([v.mesh.length]))[0, 0, 0]
    assert float(tail) == pytest.approx(float(consistent.thrust[0]), rel=1e-9)


def test_rigid_body_under_each_split():
    """Spec section 4: consistent loads keep the rigid-body eigenvalues at zero (round-off
    scatter of the near-defective block only, O(1e-2)); the paper's loads give a restoring
    couple p_c A_c (l - l_1), whose rigid pitch frequency the flexible vehicle approaches
    as 1/EI: the relative gap shrinks tenfold per tenfold EI."""
    v = default_vehicle()
    assert np.abs(rigid_eigenvalues(v.with_model("consistent-loads"))).max() < 0.05
    limit = rigid_pitch_limit(v)
    assert limit == pytest.approx(np.sqrt(7e6 * 0.5 * 18.0 / pitch_inertia(v)), rel=1e-12)
    gaps = [1 - np.abs(rigid_eigenvalues(v, s).imag).max() / limit for s in (1.0, 10.0, 100.0)]
    assert gaps[0] == pytest.approx(0.024, abs=0.002)  # docs/model.md: 2.4 % at EI x 1
    assert gaps[1] / gaps[0] == pytest.approx(0.1, rel=0.02)
    assert gaps[2] / gaps[1] == pytest.approx(0.1, rel=0.02)
    assert all(r.passed for r in rigid_body())


def test_pitch_inertia_by_the_parallel_axis_theorem():
    """J_cg = sum over elements of m_e ((x_e - x_cg)^2 + L_e^2 / 12) + rotary inertia: an
    independent derivation of the integral the check uses."""
    v = default_vehicle()
    L = v.mesh.lengths
    m = v.rhoA0 * L
    centres = v.mesh.x_nodes[:-1] + L / 2
    J = np.sum(m * ((centres - v.center_of_mass) ** 2 + L**2 / 12)) + np.sum(
        v.rhoA0 * v.I2_over_A * L)
    assert pitch_inertia(v) == pytest.approx(J, rel=1e-13)


def test_model_form_round_trips_through_json():
    form = ModelForm.model_validate({"preset": "consistent-loads", "velocity_terms": "off"})
    assert ModelForm.model_validate(form.model_dump()) == form


@pytest.mark.parametrize(("form", "balanced"), [("consistent-loads", True), ("paper", False)])
def test_consistent_loads_are_in_equilibrium_for_a_rigid_rotation(form, balanced):
    """With structure and thrust only, a rigid rotation theta about the centre of mass
    meets K theta = -a theta M 1 (the thrust turns with the body and accelerates it
    sideways) exactly under consistent loads; the paper's split leaves the couple
    p_c A_c (l - l_1) theta over. The residual is the round-off's or the couple's."""
    from fem.flight.studies.checks import STRUCTURE_AND_THRUST

    v = default_vehicle().with_model(form)
    p = Parameters().resolved(v.chamber_pressure)
    batch = flight_system(v, p, np.array([0.0]), trajectories(v, p), terms=STRUCTURE_AND_THRUST)
    m = batch.system.matrices()
    K, M = m.K[0].numpy(), m.M[0].numpy()
    x = v.mesh.x_nodes
    rotation, translation = np.zeros(v.mesh.ndof), np.zeros(v.mesh.ndof)
    rotation[0::2][: x.size] = -(x - v.center_of_mass)  # w = -(x - x_cg), w_x = -1
    rotation[1::2][: x.size] = -1.0
    translation[0::2][: x.size] = 1.0
    a = float(batch.state.sensed_acceleration[0, 0])
    residual = K @ rotation + a * (M @ translation)  # sideways: +a theta per unit mass
    if balanced:  # round-off of sums of terms up to |K| |rotation| (K_E's 1e11 entries)
        assert np.abs(residual).max() <= 1e-14 * (np.abs(K) @ np.abs(rotation)).max()
    else:
        couple = 7e6 * v.port_area  # p_c A_c at the tail instead of l_1
        assert np.abs(residual).max() == pytest.approx(couple, rel=1e-9)
