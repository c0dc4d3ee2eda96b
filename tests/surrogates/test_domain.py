"""The surrogate's domain: input order, nominal filling, standardisation, the box."""

import numpy as np
import pandas as pd
import pytest

from lvstab.errors import InputError
from surrogates.domain import TAIL, Domain
from uq.distributions import LogNormal, Normal
from uq.space import InputSpace

SPACE = InputSpace(("a", "b"), (Normal(dist="normal", mean=1.0, std=0.1),
                                LogNormal(dist="lognormal", mean=7e6, std=2e5)))
DOMAIN = Domain.of_space(SPACE)


def test_scaling_and_box_come_from_the_space_not_the_data():
    np.testing.assert_allclose(DOMAIN.mean, [1.0, 7e6], rtol=1e-12)
    np.testing.assert_allclose(DOMAIN.scale, [0.1, 2e5], rtol=1e-12)
    assert DOMAIN.low[0] == pytest.approx(SPACE.frozen[0].ppf(TAIL), rel=1e-12)
    z = DOMAIN.standardise(np.array([[1.1, 7.2e6]]))
    np.testing.assert_allclose(z, [[1.0, 1.0]], rtol=1e-12)
    assert DOMAIN.outside(np.array([[1.0, 7e6], [2.0, 7e6]])).tolist() == [False, True]


def test_inputs_by_name_in_the_model_s_order_and_nominal_fill():
    x, filled = DOMAIN.matrix(pd.DataFrame({"b": [7.1e6, 6.9e6], "a": [0.9, 1.0]}))
    np.testing.assert_array_equal(x, [[0.9, 7.1e6], [1.0, 6.9e6]])
    assert filled == []
    x, filled = DOMAIN.matrix({"a": 1.05}, fill=True)
    np.testing.assert_allclose(x, [[1.05, 7e6]]) and filled == ["b"]
    assert filled == ["b"]
    with pytest.raises(InputError, match="input: missing parameter 'b'; the model needs a, b"):
        DOMAIN.matrix({"a": [1.0]})
    with pytest.raises(InputError, match="expected 2 columns"):
        DOMAIN.matrix(np.ones((3, 3)))
    with pytest.raises(InputError, match="must be finite"):
        DOMAIN.matrix({"a": [np.nan], "b": [7e6]})


def test_round_trip_through_json():
    again = Domain.from_dict(DOMAIN.as_dict())
    assert again.names == DOMAIN.names
    np.testing.assert_array_equal(again.high, DOMAIN.high)
