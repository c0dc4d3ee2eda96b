"""Marginal distributions of the uncertain parameters and their Gaussian copula.

Each marginal maps uniform variates to values by its inverse CDF (``ppf``), so any
design on the unit cube (Monte Carlo, Latin hypercube, Sobol) becomes a sample
(:class:`uq.space.InputSpace` does it, with the copula). ``lognormal`` takes the mean
and standard deviation of the variable itself.
"""

from typing import Annotated, Literal, Protocol

import numpy as np
from pydantic import Field, model_validator
from scipy import stats

from lvstab.schema import Strict, require_below


class Frozen(Protocol):
    """A frozen distribution (as ``scipy.stats`` returns): what sampling and transforms use."""

    def cdf(self, x: np.ndarray) -> np.ndarray: ...  # noqa: D102
    def ppf(self, q: np.ndarray) -> np.ndarray: ...  # noqa: D102
    def pdf(self, x: np.ndarray) -> np.ndarray: ...  # noqa: D102
    def mean(self) -> float: ...  # noqa: D102
    def std(self) -> float: ...  # noqa: D102


class Normal(Strict):
    """Normal distribution of ``mean`` and ``std``."""

    dist: Literal["normal"]
    mean: float
    std: float = Field(gt=0)

    def frozen(self) -> Frozen:
        """The distribution as a frozen ``scipy.stats`` object."""
        return stats.norm(self.mean, self.std)


class LogNormal(Strict):
    """Lognormal distribution given by its own ``mean`` and ``std`` (not those of the log)."""

    dist: Literal["lognormal"]
    mean: float = Field(gt=0)
    std: float = Field(gt=0)

    @model_validator(mode="after")
    def _moderate_spread(self) -> "LogNormal":
        # std / mean beyond 1e3 means a log-standard deviation above 3.7: no physical
        # parameter, and (std / mean)^2 overflows long before 1e300
        if not self.std / self.mean <= 1e3:
            raise ValueError(f"std: expected at most 1000 times the mean, got {self.std:.3g} "
                             f"for mean {self.mean:.3g}")
        return self

    def frozen(self) -> Frozen:
        """The distribution as a frozen ``scipy.stats`` object."""
        sigma2 = np.log1p((self.std / self.mean) ** 2)
        return stats.lognorm(s=np.sqrt(sigma2), scale=self.mean * np.exp(-sigma2 / 2))


class Uniform(Strict):
    """Uniform distribution on ``[low, high]``."""

    dist: Literal["uniform"]
    low: float
    high: float

    @model_validator(mode="after")
    def _ordered(self) -> "Uniform":
        require_below(self, "low", "high")
        return self

    def frozen(self) -> Frozen:
        """The distribution as a frozen ``scipy.stats`` object."""
        return stats.uniform(self.low, self.high - self.low)


class TruncNormal(Strict):
    """Normal of ``mean`` and ``std`` truncated to ``[low, high]``."""

    dist: Literal["truncnormal"]
    mean: float
    std: float = Field(gt=0)
    low: float
    high: float

    @model_validator(mode="after")
    def _ordered(self) -> "TruncNormal":
        require_below(self, "low", "high")
        return self

    def frozen(self) -> Frozen:
        """The distribution as a frozen ``scipy.stats`` object."""
        a, b = (self.low - self.mean) / self.std, (self.high - self.mean) / self.std
        return stats.truncnorm(a, b, loc=self.mean, scale=self.std)


Distribution = Annotated[Normal | LogNormal | Uniform | TruncNormal, Field(discriminator="dist")]
DISTRIBUTIONS = ("normal", "lognormal", "uniform", "truncnormal")


def check_correlation(matrix: list[list[float]], names: list[str]) -> np.ndarray:
    """A valid correlation matrix for ``names``.

    Square, symmetric, unit diagonal, entries in [-1, 1], positive definite.
    Raises ``ValueError`` naming what is wrong.
    """
    R = np.asarray(matrix, dtype=float)
    n = len(names)
    if R.shape != (n, n):
        raise ValueError(f"expected a {n} x {n} matrix in the order of parameters "
                         f"({', '.join(names)}), got shape {R.shape}")
    if not np.allclose(R, R.T, atol=1e-12):
        raise ValueError("matrix must be symmetric")
    if not np.allclose(np.diag(R), 1.0):
        raise ValueError("diagonal entries must be 1")
    if np.any(np.abs(R) > 1):
        raise ValueError("entries must lie in [-1, 1]")
    smallest = float(np.linalg.eigvalsh(R).min())
    if smallest <= 1e-10:
        raise ValueError(f"matrix is not positive definite (smallest eigenvalue {smallest:.3g})")
    return R
