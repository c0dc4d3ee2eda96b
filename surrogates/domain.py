"""The surrogate's input space: names, scaling and domain, taken from an input space.

Inputs are standardised with the input space's own distributions (mean and standard
deviation of each marginal), not with the training data, so a model means the same
thing whatever sample it was trained on. The domain is the box between each
marginal's 1e-4 and 1 - 1e-4 quantiles: a query outside it is flagged
``out_of_domain`` (its prediction is an extrapolation).
"""

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from lvstab.errors import InputError

if TYPE_CHECKING:
    from uq.space import InputSpace

TAIL = 1e-4


@dataclass(frozen=True)
class Domain:
    """Per input (`d` each): ``mean`` (also the nominal value a query may leave out),
    ``scale``, and the box ``low``..``high``."""

    names: tuple[str, ...]
    mean: np.ndarray
    scale: np.ndarray
    low: np.ndarray
    high: np.ndarray

    @classmethod
    def of_space(cls, space: "InputSpace") -> "Domain":
        frozen = space.frozen
        return cls(tuple(space.names), space.mean, space.std,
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

    def matrix(self, inputs: "np.ndarray | Mapping[str, object]", *,
               fill: bool = False) -> tuple[np.ndarray, list[str]]:
        """The inputs in the model's order (`n x d`) and the names filled in.

        ``inputs``: an array already in that order, or a mapping (a DataFrame, a dict of
        columns) by name; with ``fill`` a name it leaves out takes its nominal (mean)
        value, otherwise that is an error.
        """
        if not isinstance(inputs, Mapping) and not hasattr(inputs, "columns"):
            x = np.atleast_2d(np.asarray(inputs, dtype=float))
            if x.shape[1] != len(self.names):
                raise InputError(f"input: expected {len(self.names)} columns "
                                 f"({', '.join(self.names)}), got {x.shape[1]}")
            filled: list[str] = []
        else:
            present = set(inputs.keys() if isinstance(inputs, Mapping) else inputs.columns)
            filled = [n for n in self.names if n not in present]
            if filled and not fill:
                raise InputError(f"input: missing parameter {filled[0]!r}; the model needs "
                                 + ", ".join(self.names))
            rows = {len(np.atleast_1d(np.asarray(inputs[n]))) for n in self.names
                    if n in present}
            n = rows.pop() if len(rows) == 1 else 1
            columns = [np.asarray(inputs[name], dtype=float).reshape(-1) if name in present
                       else np.full(n, self.mean[j]) for j, name in enumerate(self.names)]
            x = np.column_stack(columns)
        if not np.all(np.isfinite(x)):
            raise InputError("input: parameter values must be finite numbers")
        return x, filled

    def standardise(self, x: np.ndarray) -> np.ndarray:
        return (x - self.mean) / self.scale

    def outside(self, x: np.ndarray) -> np.ndarray:
        return np.any((x < self.low) | (x > self.high), axis=1)
