"""The likelihood of a modal test (workflows.studies.likelihood), against what must hold
without the code's help: a uniform stiffness scale ``s`` is a log-multiplier ``log s`` of
every element's ``EI`` and scales every free-free frequency by ``sqrt(s)``, so the
frequencies' log-likelihood at ``s`` is the Gaussian (or lognormal) misfit of
``sqrt(s) f(1)`` written out by hand."""

import numpy as np
import pytest

from fem.flight.definition.vehicle import default_vehicle
from lvstab.schema import validate
from tests.workflows.test_calibration import campaign
from workflows.campaigns.modal_test import ModalTest, build_article, synthetic_test
from workflows.studies.likelihood import Likelihood, StiffnessMap

SCALES = np.array([[0.9], [1.0], [1.07]])


@pytest.fixture(scope="module")
def pieces():
    config = campaign({"stiffness_scale": {"dist": "normal", "mean": 1.0, "std": 0.05}})
    vehicle = default_vehicle()
    return config, vehicle, StiffnessMap.of(config, vehicle)


def test_a_stiffness_scale_is_log_s_on_every_element(pieces):
    _, vehicle, stiffness = pieces
    lm, ok = stiffness(SCALES)
    assert ok.all() and lm.shape == (3, vehicle.mesh.n_elem)
    np.testing.assert_allclose(lm, np.log(SCALES) * np.ones((1, vehicle.mesh.n_elem)),
                               rtol=0, atol=1e-15)


@pytest.mark.parametrize("error", ["normal", "lognormal"])
def test_the_frequencies_likelihood_is_the_misfit_written_out(pieces, error):
    _, vehicle, stiffness = pieces
    data = synthetic_test(vehicle, modes=2, std_hz=0.2, seed=3)
    data["error"] = error
    test = validate(ModalTest, data)
    article = build_article(test, None)
    like = Likelihood(test, article, stiffness)
    f1 = article.frequencies(np.zeros((1, vehicle.mesh.n_elem)), 2)[0]  # s = 1
    f_m = np.array([m.frequency_hz for m in test.modes])
    std = np.array([m.std_hz for m in test.modes])
    model = np.sqrt(SCALES) * f1[None, :]  # EI scaled: omega ~ sqrt(EI)
    if error == "normal":
        r = (model - f_m) / std
    else:
        r = np.log(model / f_m) / (std / f_m)
    expected = -0.5 * np.sum(r * r, axis=1)
    # the article's eigen-solutions at s against f(1) scaled: round-off of the solver,
    # a relative 1e-10 of frequencies of order 10 Hz, times the misfit's slope
    np.testing.assert_allclose(like(SCALES), expected, rtol=1e-7, atol=1e-7)
    assert like(SCALES)[1] > like(np.array([[1.5]]))[0]  # far from the test: less likely
