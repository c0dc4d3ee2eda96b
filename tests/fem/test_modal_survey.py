"""The test article of a modal survey (fem.flight.studies.modal_survey): its frequencies against
the assembled generalised eigenproblem, the sqrt(s) law, the analytic derivatives
against finite differences, the suspension, MAC, and bad input."""

import numpy as np
import pytest
import torch

from fem.assembly import Properties, assemble
from fem.flight.ascent.variants import Variants, build_fleet
from fem.flight.definition.vehicle import default_vehicle
from fem.flight.studies.modal_survey import Article, Suspension, fleet_frequencies, mac
from fem.modes import stationary_modes
from lvstab.errors import InputError


@pytest.fixture(scope="module")
def vehicle():
    return default_vehicle()


@pytest.fixture(scope="module")
def article(vehicle):
    return Article.of(vehicle)


def test_whitened_route_equals_the_assembled_eigenproblem(vehicle, article):
    """Random element-wise stiffness against K phi = omega^2 M phi assembled per sample:
    both exact, equal to the eigen-solvers' round-off (1e-9 relative, 1e4 times it)."""
    rng = np.random.default_rng(3)
    lm = 0.1 * rng.standard_normal((5, article.n_elem))
    props = Properties.of_mesh(vehicle.mesh, 5)
    EI = props.EI * torch.exp(torch.as_tensor(lm))
    mats = assemble(vehicle.mesh, Properties(EI, props.rhoA.clone(), props.rhoI.clone()),
                    terms={"M_T", "M_R", "K_E"})
    omega2, _ = stationary_modes(mats.M, mats.K)
    expected = np.sqrt(omega2[:, 2:6].numpy()) / (2 * np.pi)
    np.testing.assert_allclose(article.frequencies(lm, 4), expected, rtol=1e-9)
    # the first mode at rest is the vehicle's own omega_1
    assert article.frequencies(np.zeros((1, article.n_elem)), 1)[0, 0] == pytest.approx(
        vehicle.omega1 / (2 * np.pi), rel=1e-10)


def test_frequencies_scale_with_the_square_root_of_the_stiffness(article):
    s = np.array([0.5, 1.0, 1.3])
    f = article.frequencies(np.log(s)[:, None] * np.ones((1, article.n_elem)), 3)
    np.testing.assert_allclose(f / f[1], np.sqrt(s)[:, None] * np.ones((1, 3)), rtol=1e-10)


def test_derivatives_are_the_strain_energy_shares(article):
    """d log f_k / d log m_e = m_e v^T S_e v / (2 omega^2) against central differences
    (step 1e-4: truncation ~1e-8, round-off ~1e-11 / 1e-4), and summing to 1/2 (f is
    homogeneous of degree 1/2 in EI)."""
    rng = np.random.default_rng(5)
    lm = 0.05 * rng.standard_normal((2, article.n_elem))
    modes = article.modes(lm, 3, derivatives=True)
    np.testing.assert_allclose(modes.dlog_frequency.sum(-1), 0.5, rtol=1e-10)
    h = 1e-4
    for e in (0, 20, 55):
        up, down = lm.copy(), lm.copy()
        up[:, e] += h
        down[:, e] -= h
        fd = (np.log(article.frequencies(up, 3)) - np.log(article.frequencies(down, 3))) / (2 * h)
        np.testing.assert_allclose(modes.dlog_frequency[:, :, e], fd, atol=1e-7)


def test_fleet_route_equals_the_general_route(vehicle, article):
    """Samples that change a segment's E/rho: the whitened route on the base article and
    each sample's own assembled eigenproblem agree (also empty and suspended)."""
    var = Variants({"segments/stage 1/E_over_rho": np.array([1.0, 1.08, 0.9])},
                   frozenset({"segments/stage 1/E_over_rho"}))
    fleet, messages = build_fleet(vehicle, var, 3)
    assert (messages == "").all()
    s = np.array([1.0, 1.03, -1.0])  # a negative scale: no vehicle
    for a in (article, Article.of(vehicle, 0.0), Article.of(vehicle, 0.5, Suspension(1e4, 20))):
        fast = fleet_frequencies(a, fleet, s, 3)
        slow = fleet_frequencies(a, fleet, s, 3, general=True)
        assert np.isnan(fast[2]).all() and np.isnan(slow[2]).all()
        np.testing.assert_allclose(fast[:2], slow[:2], rtol=1e-9)
    # the stiffer stage 1 raises every frequency
    assert (fast[1] > fast[0]).all()


def test_a_fleet_that_changes_the_mass_gets_its_own_articles(vehicle):
    """Samples with another payload mass: each sample's frequencies are those of its own
    vehicle's article (the vehicle file with the value written in), not the base
    article's whitened route."""
    from fem.flight.ascent.variants import with_values

    path = "segments/payload bay/mass_per_length"
    values = np.array([630.0, 900.0])
    fleet, _ = build_fleet(vehicle, Variants({path: values}), 2)
    assert "rhoA0" in fleet.varied
    for load in (1.0, 0.3):
        f = fleet_frequencies(Article.of(vehicle, load), fleet, np.ones(2), 2)
        for i, value in enumerate(values):
            own = Article.of(with_values(vehicle, {path: float(value)}), load)
            np.testing.assert_allclose(f[i], own.frequencies(np.zeros((1, 56)), 2)[0],
                                       rtol=1e-9)
    assert f[1, 0] < f[0, 0]  # a heavier payload, lower frequencies


def test_propellant_and_suspension_move_the_modes_the_right_way(vehicle, article):
    zero = np.zeros((1, article.n_elem))
    full = article.frequencies(zero, 3)[0]
    empty = Article.of(vehicle, 0.0).frequencies(zero, 3)[0]
    assert (empty > full).all()  # less mass, same stiffness
    soft = Article.of(vehicle, 1.0, Suspension(1e3, 20.0)).frequencies(zero, 3)[0]
    stiffer = Article.of(vehicle, 1.0, Suspension(1e5, 20.0)).frequencies(zero, 3)[0]
    # a spring only adds stiffness (Rayleigh: no frequency falls); a soft one is free-free
    # to the relative order of its bounce frequency squared over the mode's
    assert (soft >= full * (1 - 1e-12)).all() and (stiffer >= soft * (1 - 1e-12)).all()
    np.testing.assert_allclose(soft, full, rtol=1e-4)


def test_mode_shapes_and_mac(article):
    stations = np.linspace(0, 40, 9)
    m = article.modes(np.zeros((1, article.n_elem)), 3, stations)
    shapes = m.shapes[0]
    assert np.allclose(np.abs(shapes).max(axis=1), 1.0)
    # free-free bending: the k-th mode crosses zero k + 1 times along the vehicle
    dense = article.modes(np.zeros((1, article.n_elem)), 3, np.linspace(0, 40, 401)).shapes[0]
    assert [int(np.sum(np.diff(np.sign(row)) != 0)) for row in dense] == [2, 3, 4]
    M = mac(shapes, shapes)
    assert np.allclose(np.diag(M), 1.0)
    assert mac(-3 * shapes[0], shapes[0])[0, 0] == pytest.approx(1.0)
    assert mac(np.array([1.0, 0.0]), np.array([0.0, 1.0]))[0, 0] == 0.0


@pytest.mark.parametrize(("make", "field"), [
    (lambda v: Article.of(v, 1.5), "article.propellant"),
    (lambda v: Article.of(v, 1.0, Suspension(-1.0, 10.0)), "boundary.suspended.stiffness"),
    (lambda v: Article.of(v, 1.0, Suspension(1e4, 41.0)), "boundary.suspended.station"),
    (lambda v: Article.of(v, 1.0, Suspension(1e9, 20.0)), "boundary.suspended.stiffness"),
    (lambda v: Article.of(v).stations_checked([0.0, 45.0]), "shapes.stations"),
    (lambda v: Article.of(v).frequencies(np.zeros((1, 56)), 500), "modes"),
])
def test_bad_article_input_is_one_line_naming_the_field(vehicle, make, field):
    with pytest.raises(InputError) as info:
        make(vehicle)
    message = str(info.value)
    assert message.startswith(field) and "\n" not in message
