"""Active learning picks wide intervals near M_req, spread apart."""


import numpy as np

from surrogates.domain import Domain
from surrogates.refine import select
from uq.distributions import Normal
from uq.model import Predicted
from uq.space import InputSpace

SPACE = InputSpace(("a", "b"), (Normal(dist="normal", mean=0.0, std=1.0),
                                Normal(dist="normal", mean=0.0, std=1.0)))


class Model:
    """Onset a + 1 with an interval that widens with |b|: M_req = 1 sits at a = 0."""

    names = SPACE.names
    domain = Domain.of_space(SPACE)

    def predict(self, x):
        return Predicted(x[:, 0] + 1.0, 0.05 + 0.1 * np.abs(x[:, 1]))


def test_chosen_points_sit_at_the_threshold_where_the_model_is_unsure():
    chosen = select(Model(), SPACE, 1.0, 10, pool=5000, seed=3)
    assert chosen.shape == (10, 2)
    # near the limit state a = 0: sigma phi(a / sigma) is largest there, and the best
    # candidates of a pool of 5000 lie within one interval sigma(b) of it
    assert np.all(np.abs(chosen[:, 0]) <= 0.05 + 0.1 * np.abs(chosen[:, 1]))
    assert np.median(np.abs(chosen[:, 1])) > 1.0  # where the interval is wide
    gaps = np.linalg.norm(chosen[:, None] - chosen[None], axis=2)[np.triu_indices(10, 1)]
    assert gaps.min() >= 0.05 * np.sqrt(2)  # kept apart (the selection's spacing)
    np.testing.assert_array_equal(chosen, select(Model(), SPACE, 1.0, 10, pool=5000, seed=3))
