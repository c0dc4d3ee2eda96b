"""What ``uq`` needs of a model of the onset: predictions for rows of inputs.

:class:`fem`-free and surrogate-free: :class:`surrogates.model.OnsetSurrogate`
satisfies it, and so does any object with these two members (the tests use small
analytic ones).
"""

from typing import Protocol

import numpy as np


class Prediction(Protocol):
    """Per row: ``mean`` and ``std`` (the 95 % interval is ``mean +- Z95 std``): `n` each."""

    mean: np.ndarray
    std: np.ndarray


class Model(Protocol):
    """A model of the onset Mach over an input space's ``names``."""

    names: tuple[str, ...]

    def predict(self, x: np.ndarray) -> Prediction:
        """Predictions for ``x``: `n x d`, columns in the order of ``names``."""
        ...


Z95 = 1.959963984540054  # the standard normal's 97.5 % point: 95 % two-sided intervals
