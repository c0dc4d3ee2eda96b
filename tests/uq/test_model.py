"""The model protocol of ``uq`` (uq.model): what every model's predictions carry."""

import numpy as np

from uq.distributions import Normal
from uq.model import Predicted
from uq.rare_events import AssistedLimitState
from uq.space import InputSpace


def test_a_plain_prediction_is_inside_its_domain_and_broadcasts_its_std():
    p = Predicted([1.0, 1.1, 0.9], 0.0)
    assert p.std.tolist() == [0.0, 0.0, 0.0] and p.out_of_domain.tolist() == [False] * 3
    q = Predicted(np.ones(2), np.ones(2), [True, False])
    assert q.out_of_domain.dtype == bool and q.out_of_domain.tolist() == [True, False]


def test_rows_out_of_the_models_domain_are_verified():
    """A model sure of every row (std 0) but outside its domain on some: those rows,
    and only those, go to the expensive model."""
    space = InputSpace(("a",), (Normal(dist="normal", mean=0.0, std=1.0),))

    class Sure:
        names = ("a",)

        def predict(self, x):
            return Predicted(np.full(len(x), 2.0), 0.0, np.abs(x[:, 0]) > 1.0)

    asked = []

    def verify(x):
        asked.append(x[:, 0].copy())
        return np.full(len(x), 0.5)

    g = AssistedLimitState(Sure(), space, 1.0, verify)
    values = g(np.array([[0.0], [2.0], [-0.5], [-3.0]]))
    np.testing.assert_array_equal(values, [1.0, -0.5, 1.0, -0.5])
    # the rows as values: u through Phi and its inverse, a few units of round-off
    np.testing.assert_allclose(np.concatenate(asked), [2.0, -3.0], rtol=1e-12)
