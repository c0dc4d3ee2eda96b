"""Point masses and the stick table on segment vehicles (docs/vehicle-format.md
"Point masses", "Stick model"): the mass bookkeeping, the axial force's jump behind a
mass, both routes' parts, the engine as a point mass, and bad input."""

import csv

import numpy as np
import pytest
import torch

from fem.flight.ascent.parameters import Parameters
from fem.flight.ascent.states import axial_force, flight_system, trajectories
from fem.flight.ascent.variants import Variants, build_fleet, with_values
from fem.flight.definition.control_paths import control_numbers, control_paths
from fem.flight.definition.spec import (
    VehicleSpec,
    default_controlled_spec,
    default_vehicle_spec,
    load_vehicle_spec,
)
from fem.flight.definition.vehicle import Vehicle, default_vehicle
from fem.flight.studies.checks import pitch_inertia
from lvstab.errors import InputError

MASSES = [{"name": "payload", "station": 3.2, "mass": 2000.0, "inertia": 500.0},
          {"name": "avionics", "station": 4.0, "mass": 300.0},
          {"name": "engine", "station": 40.0, "mass": 1500.0, "inertia": 800.0}]


def with_masses(masses=MASSES, spec=None, **extra) -> Vehicle:
    data = (spec or default_vehicle_spec()).model_dump()
    return Vehicle(VehicleSpec.model_validate({**data, "masses": masses, **extra}))


def test_mass_centre_and_inertia_add_the_point_masses():
    bare, v = default_vehicle(), with_masses()
    assert v.mass == pytest.approx(bare.mass + 3800.0, rel=1e-14)
    moment = bare.mass * bare.center_of_mass + 2000 * 3.2 + 300 * 4.0 + 1500 * 40.0
    assert v.center_of_mass == pytest.approx(moment / v.mass, rel=1e-13)
    # the parallel-axis sum by hand, about the new centre of mass
    x = v.center_of_mass
    J = (pitch_inertia(bare) + bare.mass * (bare.center_of_mass - x) ** 2
         + sum(m["mass"] * (m["station"] - x) ** 2 + m.get("inertia", 0.0) for m in MASSES))
    assert pitch_inertia(v) == pytest.approx(J, rel=1e-12)
    # the trajectory starts with the heavier vehicle's acceleration
    p = Parameters().resolved(v.chamber_pressure)
    a0 = [trajectories(w, p).at_mach(np.array([0.0])).sensed_acceleration[0, 0]
          for w in (bare, v)]
    assert a0[1] / a0[0] == pytest.approx(bare.mass / v.mass, rel=1e-9)


def test_axial_force_jumps_by_mass_times_acceleration_behind_each_mass():
    v = with_masses()
    p = Parameters().resolved(v.chamber_pressure)
    state = trajectories(v, p).at_mach(np.array([0.3, 0.8]))
    a = state.sensed_acceleration[0]
    eps = 1e-10  # the continuous part across 2 eps, (p_x + a rhoA) 2 eps ~ 1e-5 N, and
    # P's round-off (1e-16 of 1e6 N) are below the tolerance's 1e-9 of the jump, 6e-5 N
    for m in MASSES[:2]:
        x = np.array([m["station"] - eps, m["station"] + eps])
        P = axial_force(v, state, x)[0]  # n_mach x 2
        np.testing.assert_allclose(P[:, 1] - P[:, 0], a * m["mass"], rtol=1e-9)
    # the tail: P(l^-) falls short of the thrust by the engine's share, a m_engine
    tail = axial_force(v, state, np.array([40.0 - 1e-12]))[0, :, 0]
    f_t = state.thrust[0] - state.chamber_pressure[0] * v.port_area
    np.testing.assert_allclose(tail, f_t - a * 1500.0, rtol=1e-9)


@pytest.mark.parametrize("form", ["paper", "consistent-loads"])
def test_reduced_parts_carry_the_point_masses_once(form):
    """The reduced route's weighted parts equal the projected full assembly with point
    masses (the masses sit in the lift-off parts only: the burned-propellant part
    would count them again times -b)."""
    from tests.fem.test_reduced_flight import assert_parts_sum

    v = with_masses().with_model(form)
    p = Parameters(stiffness_scale=np.array([1.0, 1.05])).resolved(v.chamber_pressure)
    batch = assert_parts_sum(v, p, np.linspace(0.0, 2.5, 5), max_mach=2.6)
    # and the masses are in them: the modal mass of the rigid translation grew by 3800 kg
    bare = default_vehicle().with_model(form)
    M = batch.system.matrices().M[0]
    Mb = flight_system(bare, p, np.array([0.0]), trajectories(bare, p)).system.matrices().M[0]
    t = torch.zeros(M.shape[0], dtype=M.dtype)
    t[0::2] = 1.0
    assert float(t @ (M - Mb) @ t) == pytest.approx(3800.0, rel=1e-9)


def write_stick(folder, spec, stick: dict | None = None) -> float:
    """``spec``'s segments as a stick table: ``folder/stick.csv`` (every float to its
    last digit) and ``folder/v.yaml``, the rest of ``spec`` with ``stick`` (default
    ``{length, table: stick.csv}``) for its segments; returns the table's length."""
    import yaml

    rows, x = [], 0.0
    for s in spec.segments:
        rows.append({"station": x, "EI": s.mass_per_length * s.E_over_rho * s.I2_over_A,
                     "mass_per_length": s.mass_per_length,
                     "radius": float(np.sqrt(2 * s.I2_over_A)), "I2_over_A": s.I2_over_A,
                     "elements": s.elements, "propellant_fraction": s.propellant_fraction,
                     "name": s.name})
        x += s.length
    with open(folder / "stick.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows({k: repr(v) if isinstance(v, float) else v for k, v in r.items()}
                         for r in rows)
    body = {k: v for k, v in spec.model_dump(mode="json").items() if k != "segments"}
    (folder / "v.yaml").write_text(yaml.safe_dump(
        {**body, "stick": stick or {"length": x, "table": "stick.csv"}}))
    return x


def test_stick_table_gives_the_same_vehicle_as_its_segments(tmp_path):
    spec = default_vehicle_spec()
    write_stick(tmp_path, spec)
    v, bare = Vehicle(load_vehicle_spec(tmp_path / "v.yaml")), default_vehicle()
    assert [s.name for s in v.spec.segments] == [s.name for s in spec.segments]
    for name in ("EI", "rhoA", "rhoI", "radius"):  # E/rho = EI / (rhoA I2/A): round-off
        np.testing.assert_allclose(v.mesh.element_values(name), bare.mesh.element_values(name),
                                   rtol=1e-14)
    # omega_1 from the free-free eigen-solve: the inputs' 1e-16 differences come out
    # amplified by lambda_max / lambda_1 (1.2e6 here), so to ~1e-10
    assert v.omega1 == pytest.approx(bare.omega1, rel=1e-9)


def test_a_stick_row_without_i2_over_a_is_a_thin_shell(tmp_path):
    """A stick table without ``I2_over_A`` takes a thin shell's ``r^2 / 2`` (``I = pi r^3
    t``, ``A = 2 pi r t``): the default vehicle's rows with only their radius (its
    segments' ``sqrt(2 I2/A)``) give its segments' own ``I2_over_A`` (the file's 0.0625
    .. 1.3039), so its rotary inertia ``rhoI = rhoA I2/A`` and its stiffness, to
    round-off."""
    spec = default_vehicle_spec()
    write_stick(tmp_path, spec)
    with open(tmp_path / "stick.csv", newline="") as f:
        rows = [{k: v for k, v in r.items() if k != "I2_over_A"} for r in csv.DictReader(f)]
    with open(tmp_path / "stick.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    v, bare = Vehicle(load_vehicle_spec(tmp_path / "v.yaml")), default_vehicle()
    for got, want in zip(v.spec.segments, spec.segments, strict=True):
        assert got.I2_over_A == pytest.approx(want.I2_over_A, rel=1e-14)
    for name in ("EI", "rhoA", "rhoI"):
        np.testing.assert_allclose(v.mesh.element_values(name), bare.mesh.element_values(name),
                                   rtol=1e-14)


def test_engine_as_a_point_mass_gives_the_nozzle_its_numbers():
    spec = default_controlled_spec().model_dump()
    spec["control"]["engine"] = {"point_mass": "engine"}
    v = with_masses(spec=VehicleSpec.model_validate({**spec, "masses": MASSES}))
    numbers = control_numbers(v.spec)
    assert numbers["control/engine/mass"] == 1500.0
    assert numbers["control/engine/inertia"] == 800.0
    assert numbers["control/engine/arm"] == 0.0  # at the gimbal (the tail)
    assert "control/engine/mass" not in control_paths(v.spec)  # vary masses/engine/mass
    assert with_values(v, {"masses/engine/mass": 1200.0}).mass == pytest.approx(v.mass - 300)
    assert control_numbers(with_values(v, {"masses/engine/mass": 1200.0}).spec)[
        "control/engine/mass"] == 1200.0


@pytest.mark.parametrize(("change", "message"), [
    ({"masses": [{**MASSES[0], "station": 3.5}]}, r"masses\.payload\.station: expected a node"),
    ({"masses": [{**MASSES[0], "offset": 0.3}]}, r"offset: a point mass off the axis"),
    ({"masses": [{**MASSES[0], "mass": 0.0}]}, r"masses\.0\.mass"),
    ({"masses": [MASSES[0], MASSES[0]]}, r"masses: names must be unique"),
])
def test_bad_point_masses_are_refused_in_one_line(change, message):
    with pytest.raises(InputError, match=message):
        from lvstab.schema import validate

        validate(VehicleSpec, {**default_vehicle_spec().model_dump(), **change})


def test_a_campaign_refuses_to_vary_a_point_mass():
    v = with_masses()
    with pytest.raises(InputError, match=r"masses/payload/mass: the samples of an analysis "
                                         r"share their point masses"):
        build_fleet(v, Variants({"masses/payload/mass": np.array([1900.0, 2100.0])}), 2)
