"""The coefficient table (fem.flight.ascent.coefficients): the damping rule stated once and
the physics it encodes, and a new uncertain parameter declared in a test-local table
entering the full and the reduced route alike."""

import numpy as np
import pytest
import torch

from fem.assembly import Properties
from fem.eigen import ReducedBasis
from fem.flight.ascent.coefficients import (
    TABLE,
    Pair,
    damping_frequency,
    damping_weight,
    default_scalars,
    field_stiffness,
)
from fem.flight.ascent.parameters import Parameters
from fem.flight.ascent.reduced import ReducedFlight
from fem.flight.ascent.states import flight_system, trajectories, vehicle_summary
from fem.flight.definition.vehicle import default_vehicle
from fem.flight.search.solver import Solver


def test_the_reduced_damping_weight_is_the_full_damping_multiplied_out():
    """``C_s = 2 zeta / omega_1(s) K_E(s)`` with ``K_E(s) = s K_E0``: the weight of
    ``K_E0`` is the reduced route's, to a few units of round-off."""
    zeta, omega1 = 0.02, 70.0
    s = np.array([0.8, 1.0, 1.3])
    full = 2 * zeta / damping_frequency(omega1, s) * s
    np.testing.assert_allclose(damping_weight(zeta, omega1, s), full, rtol=1e-15)


def test_the_first_frequency_at_rest_scales_with_the_root_of_the_stiffness():
    """The mass unchanged, ``K_E`` linear in ``EI``: the eigenvalues of ``K x = w^2 M x``
    scale with ``s``, the frequencies with ``sqrt(s)`` (eigen solution round-off 1e-12)."""
    v = default_vehicle()
    base = vehicle_summary(v).first_elastic_frequency
    for s in (0.81, 1.21):
        scaled = vehicle_summary(v, Parameters(stiffness_scale=[s])).first_elastic_frequency
        assert scaled == pytest.approx(damping_frequency(base, s), rel=1e-9)


def test_a_field_multiplies_each_element_by_the_exponential_of_its_value():
    """``EI_0 exp(g)`` element by element (a first-order ``1 + g`` is off by ``g^2 / 2``,
    5e-3 at ``g = 0.1``); a non-finite value leaves its element at ``EI_0``."""
    EI0 = np.array([[2.0e9, 3.0e9, 4.0e9]])
    g = np.array([[0.1, -0.2, np.nan]])
    np.testing.assert_allclose(field_stiffness(EI0, g),
                               [[2.0e9 * np.exp(0.1), 3.0e9 * np.exp(-0.2), 4.0e9]], rtol=1e-15)


def test_the_properties_at_rest_are_the_segments():
    """At lift-off and rest the table's sums are the vehicle's own segment properties
    (``EI`` times the scale; ``rhoI = rhoA I2/A``: round-off of one product)."""
    v = default_vehicle()
    mesh = Properties.of_mesh(v.mesh)
    props = TABLE.at_rest(v, [1.0, 1.3])
    np.testing.assert_array_equal(props.EI.numpy(), np.stack([mesh.EI[0], 1.3 * mesh.EI[0]]))
    np.testing.assert_array_equal(props.rhoA.numpy()[0], mesh.rhoA[0].numpy())
    np.testing.assert_allclose(props.rhoI.numpy()[0], mesh.rhoI[0].numpy(), rtol=1e-15)
    assert float(props.rhoA_dot.abs().max()) == 0.0


# -- a toy uncertain parameter: extra mass per length over the payload bay ----------------
PAYLOAD = (2.0, 4.5)  # m from the nose
EXTRA = np.array([0.0, 40.0, 120.0])  # kg/m, one per sample


def _toy_table():
    """The default table plus one pair in ``rhoA`` and one in ``rhoI``: the payload
    bay's indicator times each sample's ``extra`` mass per length."""
    def fields(v):
        bay = ((v.element_centres > PAYLOAD[0]) & (v.element_centres < PAYLOAD[1])).astype(float)
        return {"bay": bay, "bay_I": bay * v.I2_over_A}

    def scalars(v, state, s, nfs):
        out = default_scalars(v, state, s, nfs)
        # each state's sample: the fleet's ids are the rows the state was taken for
        out["extra"] = np.repeat(EXTRA[state.fleet.ids], state.mach.shape[1])
        return out

    from dataclasses import replace

    table = TABLE.with_pair("rhoA", Pair("bay", "extra")).with_pair("rhoI", Pair("bay_I", "extra"))
    return replace(table, scalars=scalars, extra_fields=fields)


def test_a_toy_parameter_enters_both_routes_alike():
    """Declared only in the table, the extra mass reaches every term that reads
    ``rhoA``/``rhoI`` in both routes: the reduced route's weighted parts equal the
    full route's projected matrices to round-off (sums of ~20 terms up to 1e4 times the
    result, as the default table's test), it adds exactly ``extra x bay length`` to the
    full route's mass, and the two routes' eigenvalues agree to the reduced route's
    accuracy."""
    v = default_vehicle()
    table = _toy_table()
    p = Parameters(stiffness_scale=[1.0, 0.98, 1.03]).resolved(v.chamber_pressure)
    traj = trajectories(v, p, max_mach=2.8)
    mach = np.linspace(0.2, 2.6, 5)
    plain = flight_system(v, p, mach, traj).system.matrices()
    toy = flight_system(v, p, mach, traj, table=table)
    bay = float(np.sum(v.mesh.lengths * table.extra_fields(v)["bay"]))
    # translation mass: 1^T M 1 over the w dofs (rows of the rigid translation)
    ones = torch.as_tensor(_translation(v.mesh))
    added = (ones @ toy.system.matrices().M @ ones) - (ones @ plain.M @ ones)
    np.testing.assert_allclose(added.numpy().reshape(3, -1),
                               np.repeat(EXTRA[:, None] * bay, mach.size, axis=1), rtol=1e-9,
                               atol=1e-9 * v.mass)
    basis = ReducedBasis.of_beam(v.mesh, Properties.of_mesh(v.mesh), 16)
    flight = ReducedFlight(v, basis, table=table)
    assert any("[bay]" in part.name for part in flight.parts)
    got = flight.matrices(flight.weights(toy.state, p.stiffness_scale, p.normal_force_scale))
    want = toy.system.project(basis.Phi)
    for X in "MCK":
        a, b = getattr(want, X), getattr(got, X)
        assert float((a - b).abs().max() / a.abs().max()) < 1e-13, X
    rows = np.repeat(np.arange(3), mach.size)
    at = np.tile(mach, 3)
    full = Solver(v, "full", table=table)(p, traj, rows, at)
    reduced = Solver(v, "reduced", table=table)(p, traj, rows, at)
    low = slice(4, 12)  # the four lowest elastic pairs, past the four rigid-body values
    err = np.abs(reduced[:, low] - full[:, low]) / np.abs(full[:, low])
    assert err.max() < 3e-3  # the Galerkin error bound of these modes (Solver: 2.2e-3)
    # and the parameter matters: the heaviest sample's first bending pair moves by more
    # than three times that bound at every Mach number
    plain_values = Solver(v, "full")(p, traj, rows, at)
    shift = np.abs(full[-5:, 4] - plain_values[-5:, 4]) / np.abs(plain_values[-5:, 4])
    assert shift.min() > 3 * 3e-3, shift


def _translation(mesh) -> np.ndarray:
    """The rigid translation ``w = 1``: every node's ``w`` dof 1, slopes and the
    elements' interior (hierarchical, vanishing at the nodes) dofs 0; the free dofs."""
    full = np.zeros(mesh.n_dof_full)
    full[: 2 * (mesh.n_elem + 1) : 2] = 1.0
    return full[mesh.free]


def _vehicles():
    from tests.fem.test_tanks import flow_tank, motor_tank, with_tank
    from tests.fem.test_vehicle_masses import with_masses

    return {"default": default_vehicle, "point masses": with_masses, "tank": with_tank,
            "draining tank": motor_tank, "tank on its own flow": flow_tank}


@pytest.mark.parametrize("name", ["default", "point masses", "tank", "draining tank",
                                  "tank on its own flow"])
def test_the_tables_axial_force_is_eq_43(name):
    """The five pairs of ``P(x)`` summed by the full route equal eq 43 written out on its
    own (``fem.flight.ascent.states.axial_force``: the mass ahead of the burned vehicle, point
    masses and the tanks' liquid on their bottoms) at every quadrature point,
    perturbed parameters, Mach 0.1 to 2.5 (sums of terms up to 1e7 N: 1e-12 relative
    to the largest)."""
    from fem.flight.ascent.states import axial_force

    v = _vehicles()[name]()
    p = Parameters(stiffness_scale=[1.0, 0.97], nose_drag_scale=[1.1, 0.9],
                   friction_scale=[0.9, 1.2], chamber_pressure=[7.2e6, 6.8e6]
                   ).resolved(v.chamber_pressure)
    traj = trajectories(v, p)
    mach = np.linspace(0.1, min(2.5, 0.99 * float(traj.burnout_mach.min())), 4)
    batch = flight_system(v, p, mach, traj)
    x = v.mesh.x_quad
    want = axial_force(v, batch.state, x).reshape(-1, *x.shape)
    got = batch.loads.axial_force.numpy()
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * np.abs(want).max())
