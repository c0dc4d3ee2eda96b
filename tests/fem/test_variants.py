"""Any vehicle quantity as an uncertain parameter: paths, per-sample vehicles, the
batched kernel against each sample's own vehicle file."""

import numpy as np
import pytest

from fem.flight.ascent.parameters import Parameters
from fem.flight.ascent.variants import Variants, build_fleet, resolve, valid_paths
from fem.flight.definition.spec import VehicleSpec
from fem.flight.definition.vehicle import Vehicle, default_vehicle
from fem.flight.search.onset import onset_mach
from lvstab.errors import InputError

STAGE = "segments/stage 2/E_over_rho"
PAYLOAD = "segments/payload bay/mass_per_length"


@pytest.fixture(scope="module")
def vehicle():
    return default_vehicle()


def written(vehicle: Vehicle, changes: dict) -> Vehicle:
    """The vehicle file with ``changes`` (path: absolute value) written in by hand."""
    data = vehicle.spec.model_dump()
    for path, value in changes.items():
        keys = path.split("/")
        if keys[0] == "segments":
            seg = next(s for s in data["segments"] if s["name"] == keys[1])
            seg[keys[2]] = value
        else:
            data[keys[0]][keys[1]] = value
    return Vehicle(VehicleSpec.model_validate(data))


def test_paths_name_the_file_fields_and_bad_ones_say_what_is_near(vehicle):
    spec = vehicle.spec
    assert STAGE in valid_paths(spec) and "motor/area_ratio" in valid_paths(spec)
    assert resolve(spec, "nose/cone_length").places == (("nose", "cone_length"),)
    # a pattern shares one draw among the segments it matches
    assert [i for i, _ in resolve(spec, "segments/nose cone */E_over_rho").places] == [0, 1, 2, 3]
    with pytest.raises(InputError, match=r"^segments/stage 3/E_over_rho: no such numeric "
                       r"field.*nearest: segments/stage 2/E_over_rho"):
        resolve(spec, "segments/stage 3/E_over_rho")
    with pytest.raises(InputError, match="nearest: motor/area_ratio"):
        resolve(spec, "motor/area_ration")
    with pytest.raises(InputError, match="not a numeric field"):
        resolve(spec, "segments/stage 2/name")
    with pytest.raises(InputError, match="not a numeric field"):
        resolve(spec, "flight/gravity")
    with pytest.raises(InputError, match="change the mesh"):
        resolve(spec, "segments/stage 2/length")
    with pytest.raises(InputError, match="needs a nominal value"):  # radius is derived
        resolve(spec, "segments/stage 2/radius", scale=True)
    # the one of a pair the file gives: target_thrust, not throat_area
    with pytest.raises(InputError, match="gives motor/target_thrust instead"):
        resolve(spec, "motor/throat_area")


def test_scale_multiplies_the_nominal_and_a_pattern_moves_every_match(vehicle):
    var = Variants({"segments/nose cone */mass_per_length": np.array([1.5])},
                   frozenset({"segments/nose cone */mass_per_length"}))
    fleet, bad = build_fleet(vehicle, var, 1)
    assert bad.tolist() == [""]
    nominal = vehicle.rhoA0
    seg = vehicle.mesh.segment_of
    np.testing.assert_allclose(fleet.full("rhoA0")[0], np.where(np.isin(seg, [0, 1, 2, 3]),
                                                                1.5 * nominal, nominal))
    assert {"rhoA0", "EI0", "mass", "omega1"} <= fleet.varied
    assert "radii" not in fleet.varied  # radius follows I2/A only


def test_batched_samples_equal_their_own_vehicle_files(vehicle):
    """The kernel's per-sample vehicles against each sample's vehicle file analysed
    alone (full model both: the same equations, the trajectories integrated in
    another batch, within their 1e-10 tolerance)."""
    draws = {STAGE: np.array([0.85, 1.1]), PAYLOAD: np.array([1.3, 0.8]),
             "motor/area_ratio": np.array([7.0, 9.0]), "nose/cone_length": np.array([2.0, 3.0])}
    scaled = frozenset({STAGE, PAYLOAD})
    params = Parameters(variants=Variants(draws, scaled))
    batched = {m: onset_mach(vehicle, params, method=m) for m in ("full", "reduced")}
    nominal = {STAGE: 2.564e7, PAYLOAD: 631.605855654}
    for i in range(2):
        own = written(vehicle, {k: v[i] * nominal.get(k, 1.0) for k, v in draws.items()})
        for method, together in batched.items():  # reduced: each sample in its own basis
            alone = onset_mach(own, Parameters(), method=method)
            assert together.status[i] == "ok" and together.type[i] == alone.type[0]
            assert together.mach[i] == pytest.approx(alone.mach[0], abs=1e-6)
            assert together.end_mach[i] == pytest.approx(alone.end_mach[0], abs=1e-6)
    batched = batched["full"]
    # and the changes matter: far more than the tolerance from the nominal onset
    assert np.all(np.abs(batched.mach - onset_mach(vehicle, Parameters()).mach[0]) > 1e-3)


def test_reduced_kernel_with_per_sample_vehicles_meets_the_full_model(vehicle, rng):
    """Samples whose stiffness, mass and inertia differ element by element, each in its
    own modal basis with the truncation correction: within the reduced kernel's
    accuracy of the full model (docs/model.md: 2.6e-5 for k = 16; 1e-4 keeps a factor
    four for random draws, as for the five scalar parameters)."""
    n = 3
    draws = {STAGE: rng.uniform(0.8, 1.2, n), PAYLOAD: rng.uniform(0.8, 1.2, n),
             "segments/stage 1/I2_over_A": rng.uniform(0.9, 1.1, n)}
    log = 0.1 * rng.standard_normal((n, vehicle.mesh.n_elem))
    p = Parameters(stiffness_scale=rng.normal(1, 0.05, n),
                   variants=Variants(draws, frozenset(draws), log))
    reduced = onset_mach(vehicle, p)
    full = onset_mach(vehicle, p, method="full")
    assert np.all(reduced.status == "ok")
    np.testing.assert_allclose(reduced.mach, full.mach, atol=1e-4)


def test_a_constant_log_stiffness_is_a_stiffness_scale(vehicle):
    """``EI exp(c)`` element by element is ``stiffness_scale = exp(c)``."""
    c = np.array([-0.1, 0.08])
    log = np.repeat(c[:, None], vehicle.mesh.n_elem, axis=1)
    field = onset_mach(vehicle, Parameters(variants=Variants(log_stiffness=log)))
    scalar = onset_mach(vehicle, Parameters(stiffness_scale=np.exp(c)))
    np.testing.assert_allclose(field.mach, scalar.mach, atol=1e-6)


def test_an_invalid_sample_is_recorded_and_the_others_go_on(vehicle):
    var = Variants({PAYLOAD: np.array([1.1, -0.5, 0.9]),
                    "segments/stage 1/propellant_fraction": np.array([0.85, 0.85, 1.2])},
                   frozenset({PAYLOAD}))
    o = onset_mach(vehicle, Parameters(variants=var))
    assert o.status.tolist() == ["ok", "failed", "failed"]
    assert o.message[1].startswith("segments/payload bay/mass_per_length: Input should be "
                                   "greater than 0")
    assert o.message[2].startswith("segments/stage 1/propellant_fraction: Input should be "
                                   "less than 1")
    nan = onset_mach(vehicle, Parameters(variants=Variants(
        {PAYLOAD: np.array([1.0, 1.0]), STAGE: np.array([1.0, np.nan])})))
    assert nan.message[1] == f"{STAGE}: expected a finite number, got nan"
    alone = onset_mach(vehicle, Parameters(variants=Variants(
        {PAYLOAD: np.array([1.1])}, frozenset({PAYLOAD}))))
    assert o.mach[0] == pytest.approx(alone.mach[0], abs=1e-6)


def test_one_non_finite_field_value_fails_its_sample_only(vehicle):
    """A sample is valid when every one of its values is finite: a field with a single
    NaN element fails that sample (not only a field that is NaN everywhere), and the
    other samples keep their own fields."""
    log = np.zeros((3, vehicle.mesh.n_elem))
    log[1, 5] = np.nan
    log[2] = 0.01
    fleet, messages = build_fleet(vehicle, Variants(log_stiffness=log), 3)
    assert messages.tolist() == ["", "fields.stiffness: non-finite field values", ""]
    ei = np.broadcast_to(fleet.rows("EI0"), (3, vehicle.mesh.n_elem))
    np.testing.assert_allclose(ei[2], ei[0] * np.exp(0.01), rtol=1e-14)

def test_unchanged_variants_change_nothing(vehicle):
    """Scale 1 on a split field: the parts split element by element sum to the fixed
    ones (round-off apart)."""
    var = Variants({STAGE: np.ones(2), PAYLOAD: np.ones(2)}, frozenset({STAGE, PAYLOAD}))
    p = Parameters(stiffness_scale=np.array([0.95, 1.05]))
    np.testing.assert_allclose(onset_mach(vehicle, p.with_fleet(None)).mach,
                               onset_mach(vehicle, Parameters(stiffness_scale=p.stiffness_scale,
                                                              variants=var)).mach, atol=1e-9)


def test_gradients_of_the_named_parameters_on_per_sample_vehicles(vehicle):
    """``dM*/dtheta`` on a sample's own vehicle: as on its vehicle file alone."""
    var = Variants({STAGE: np.array([0.9])}, frozenset({STAGE}))
    batched = onset_mach(vehicle, Parameters(variants=var), gradient=True)
    alone = onset_mach(written(vehicle, {STAGE: 0.9 * 2.564e7}), Parameters(), gradient=True)
    assert batched.gradient_names[:5] == alone.gradient_names
    np.testing.assert_allclose(batched.gradient[:, :5], alone.gradient, rtol=2e-3, atol=1e-9)


def test_gradients_of_paths_and_field_directions_match_central_differences(vehicle):
    """``dM*/dtheta`` of a vehicle path and of two stiffness-field directions against
    central differences of the onset (``h = 1e-3``, onsets located to ``tol = 1e-9``:
    as for the named parameters in tests/fem/test_gradient.py, relative 1e-3)."""
    rng = np.random.default_rng(5)
    n, h = 2, 1e-3
    x = vehicle.element_centres / vehicle.mesh.length
    directions = {"tilt": 0.05 * (x - 0.5), "bump": 0.05 * np.exp(-((x - 0.3) / 0.1) ** 2)}
    stage = np.array([1.0, 1.05])
    log = 0.03 * rng.standard_normal((n, vehicle.mesh.n_elem))
    got = onset_mach(vehicle, Parameters(variants=Variants(
        {STAGE: stage}, frozenset({STAGE}), log, directions)), gradient=True)
    assert got.gradient_names[5:] == (STAGE, "tilt", "bump") and got.has_gradient.all()
    moves = {STAGE: (np.concatenate([stage * (1 + h), stage * (1 - h)]),
                     np.concatenate([log, log]), 2 * h * stage)}
    for name, d in directions.items():
        moves[name] = (np.concatenate([stage, stage]),
                       np.concatenate([log + h * d, log - h * d]), np.full(n, 2 * h))
    for j, (name, (values, logs, step)) in enumerate(moves.items()):
        o = onset_mach(vehicle, Parameters(variants=Variants(
            {STAGE: values}, frozenset({STAGE}), logs)), tol=1e-9)
        reference = (o.mach[:n] - o.mach[n:]) / step
        np.testing.assert_allclose(got.gradient[:, 5 + j], reference, rtol=1e-3, err_msg=name)
