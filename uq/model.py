"""What ``uq`` needs of a model of the onset: predictions for rows of inputs.

:class:`fem`-free and surrogate-free: :class:`surrogates.model.OnsetSurrogate`
satisfies it, so does the finite element model's onset
(:class:`workflows.studies.limit_states.FiniteElementOnsets`, ``std`` zero), and so does any
object with these two members (the tests use small analytic ones, returning
:class:`Predicted`).
"""

from dataclasses import dataclass
from typing import Protocol

import numpy as np


class Prediction(Protocol):
    """Per row (`n` each): ``mean``, ``std`` and ``out_of_domain``.

    The 95 % interval is ``mean +- Z95 std``; ``out_of_domain`` is True where the row
    lies outside the inputs the model was built on (its answer there is an
    extrapolation, and the methods verify it).
    """

    mean: np.ndarray
    std: np.ndarray
    out_of_domain: np.ndarray


@dataclass(frozen=True)
class Predicted:
    """A :class:`Prediction` as plain arrays.

    ``out_of_domain`` all False unless given (a model without a domain).
    """

    mean: np.ndarray
    std: np.ndarray
    out_of_domain: np.ndarray | None = None

    def __post_init__(self) -> None:
        mean = np.asarray(self.mean, dtype=float)
        object.__setattr__(self, "mean", mean)
        object.__setattr__(self, "std", np.broadcast_to(np.asarray(self.std, dtype=float),
                                                        mean.shape))
        outside = (np.zeros(mean.shape, dtype=bool) if self.out_of_domain is None
                   else np.asarray(self.out_of_domain, dtype=bool))
        object.__setattr__(self, "out_of_domain", outside)


class Model(Protocol):
    """A model of the onset Mach over an input space's ``names``."""

    names: tuple[str, ...]

    def predict(self, x: np.ndarray) -> Prediction:
        """Predictions for ``x``: `n x d`, columns in the order of ``names``."""
        ...


Z95 = 1.959963984540054  # the standard normal's 97.5 % point: 95 % two-sided intervals
