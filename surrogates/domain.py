"""The surrogate's input space: the campaign's parameters, their scaling and domain.

Inputs are standardised with the campaign's own distributions (mean and standard
deviation of each marginal), not with the training data, so a model means the
same thing whatever sample it was trained on. The domain is the box between each
marginal's 1e-4 and 1 - 1e-4 quantiles: a query outside it is flagged
``out_of_domain`` (its prediction is an extrapolation).
"""

from dataclasses import dataclass

import numpy as np
import pandas as pd

from lvstab.errors import InputError

TAIL = 1e-4


@dataclass(frozen=True)
class Domain:
    names: tuple[str, ...]
    mean: np.ndarray  # `d`
    scale: np.ndarray  # `d`
    low: np.ndarray  # `d`
    high: np.ndarray  # `d`

    @classmethod
    def of_campaign(cls, config) -> "Domain":
        frozen = [d.frozen() for d in config.parameters.values()]
        return cls(tuple(config.names), np.array([f.mean() for f in frozen]),
                   np.array([f.std() for f in frozen]),
                   np.array([f.ppf(TAIL) for f in frozen]),
                   np.array([f.ppf(1 - TAIL) for f in frozen]))

    def as_dict(self) -> dict:
        return {"names": list(self.names), "mean": self.mean.tolist(),
                "scale": self.scale.tolist(), "low": self.low.tolist(),
                "high": self.high.tolist(), "tail": TAIL}

    @classmethod
    def from_dict(cls, d: dict) -> "Domain":
        return cls(tuple(d["names"]), *(np.asarray(d[k], dtype=float)
                                        for k in ("mean", "scale", "low", "high")))

    def matrix(self, frame: pd.DataFrame) -> np.ndarray:
        """The inputs of ``frame`` in the model's order: `n x d`; names checked."""
        missing = [n for n in self.names if n not in frame.columns]
        if missing:
            raise InputError(f"input: missing parameter {missing[0]!r}; the model needs "
                             + ", ".join(self.names))
        x = np.column_stack([frame[n].to_numpy(dtype=float) for n in self.names])
        if not np.all(np.isfinite(x)):
            raise InputError("input: parameter values must be finite numbers")
        return x

    def standardise(self, x: np.ndarray) -> np.ndarray:
        return (x - self.mean) / self.scale

    def outside(self, x: np.ndarray) -> np.ndarray:
        return np.any((x < self.low) | (x > self.high), axis=1)
