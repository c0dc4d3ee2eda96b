"""First and total order Sobol indices of a model's output (SALib).

Saltelli's sampling on the unit cube, mapped through the input space's marginals
without their copula (the indices assume independent inputs: with a correlation in
the space they describe its independent version), ``sobol.analyze`` with its
bootstrap confidence intervals.
"""

from dataclasses import dataclass

import numpy as np
from SALib.analyze import sobol
from SALib.sample import sobol as sobol_sample

from uq.model import Model
from uq.space import InputSpace


@dataclass(frozen=True)
class SobolIndex:
    """``S1``, ``ST`` and their 95 % half-widths ``S1_conf``, ``ST_conf``."""

    S1: float
    S1_conf: float
    ST: float
    ST_conf: float


@dataclass(frozen=True)
class SobolIndices:
    """The indices by input name, in the space's order."""

    indices: dict[str, SobolIndex]

    def ranking(self) -> list[str]:
        """Names by total index, largest first."""
        return sorted(self.indices, key=lambda k: -self.indices[k].ST)

    def as_dict(self) -> dict[str, dict[str, float]]:
        """The indices as ``{name: {first, total, ...}}``."""
        return {name: vars(i).copy() for name, i in self.indices.items()}


def sobol_indices(model: Model, space: InputSpace, *, n: int = 8192,
                  seed: int = 3, resamples: int = 500) -> SobolIndices:
    """Sobol indices of ``model``'s mean prediction over ``space``.

    Parameters
    ----------
    model : uq.model.Model
        Evaluated on ``n (d + 2)`` rows (Saltelli's design, first and total order).
    space : uq.space.InputSpace
        The inputs; indices are of independent inputs (the correlation is dropped,
        as Sobol's decomposition assumes).
    n : int
        Base sample size.
    seed : int
        The design's and the bootstrap's stream.
    resamples : int
        Bootstrap resamples of the 95 % confidence half-widths.

    Returns
    -------
    SobolIndices
        First and total order indices with confidence half-widths, per input.
    """
    names = list(space.names)
    problem = {"num_vars": len(names), "names": names, "bounds": [[0.0, 1.0]] * len(names)}
    u = sobol_sample.sample(problem, n, calc_second_order=False, seed=seed)
    y = np.asarray(model.predict(space.independent().from_unit(u)).mean, dtype=float)
    result = sobol.analyze(problem, y, calc_second_order=False, num_resamples=resamples,
                           conf_level=0.95, seed=seed)
    return SobolIndices({name: SobolIndex(float(result["S1"][j]), float(result["S1_conf"][j]),
                                          float(result["ST"][j]), float(result["ST_conf"][j]))
                         for j, name in enumerate(names)})
