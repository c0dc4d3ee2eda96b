"""Gaussian random fields by their Karhunen-Loeve expansion on a one-dimensional mesh.

A stationary field ``g(x)`` of unit variance and correlation ``rho(|x - y| / l)`` is
expanded as ``g(x) = sum_k sqrt(lambda_k) phi_k(x) xi_k`` with independent standard
normal ``xi_k``; ``lambda_k, phi_k`` are the eigenpairs of the covariance operator
``int rho(x, y) phi(y) dy = lambda phi(x)``, discretised by the Nystroem method on
quadrature points ``x_i`` with weights ``w_i`` (element centres and lengths: a field
constant per element), solved by :func:`scipy.linalg.eigh` on the symmetric form
``W^1/2 R W^1/2``. The eigenvalues sum to the operator's trace, ``sum w_i`` (the
domain's length); the expansion keeps the fewest terms whose share of it reaches
``variance_share``.

Kernels: ``exponential`` ``rho = exp(-d / l)`` (rough, Markov: the one with a known
analytic expansion, :func:`exponential_eigenvalues`) and ``squared_exponential``
``rho = exp(-d^2 / (2 l^2))`` (smooth; the OpenTURNS and scikit-learn convention).
Each mode's sign is fixed so that ``int phi_k(x) (1 + (x - x_0) / L) dx > 0``: the
same realisation for the same coefficients on any machine.
"""

from dataclasses import dataclass

import numpy as np
from scipy.linalg import eigh
from scipy.optimize import brentq

KERNELS = ("exponential", "squared_exponential")


def correlation(kernel: str, distance: np.ndarray, length: float) -> np.ndarray:
    """``rho(d)`` of ``kernel`` at distances ``d`` for correlation length ``length``."""
    d = np.abs(np.asarray(distance, dtype=float)) / length
    if kernel == "exponential":
        return np.exp(-d)
    if kernel == "squared_exponential":
        return np.exp(-0.5 * d * d)
    raise ValueError(f"kernel: expected {' | '.join(KERNELS)}, got {kernel!r}")


@dataclass(frozen=True)
class KarhunenLoeve:
    """A truncated expansion on ``points`` with quadrature ``weights``.

    ``eigenvalues`` (`m`, descending), ``modes`` (`n x m`, the eigenfunctions at the
    points), ``all_eigenvalues`` (`n`) and the ``total`` variance (the operator's
    trace) they share; ``std`` scales the field.
    """

    points: np.ndarray
    weights: np.ndarray
    kernel: str
    length: float
    std: float
    eigenvalues: np.ndarray
    modes: np.ndarray
    all_eigenvalues: np.ndarray
    total: float

    @property
    def terms(self) -> int:
        """The number of retained terms ``m``."""
        return int(self.eigenvalues.size)

    @property
    def retained_share(self) -> float:
        """``sum_{k <= m} lambda_k / trace``: the share of the variance kept."""
        return float(self.eigenvalues.sum() / self.total)

    def field(self, xi: np.ndarray) -> np.ndarray:
        """``std g(x_i)`` for coefficients ``xi`` (`N x m`, or `m`): `N x n` (or `n`)."""
        xi = np.asarray(xi, dtype=float)
        if xi.shape[-1] != self.terms:
            raise ValueError(f"xi: expected {self.terms} coefficients per sample, "
                             f"got {xi.shape[-1]}")
        return self.std * (xi * np.sqrt(self.eigenvalues)) @ self.modes.T

    def pointwise_variance(self) -> np.ndarray:
        """Variance of ``std g(x_i)`` the truncated expansion keeps at each point: `n`."""
        return self.std**2 * (self.modes**2 @ self.eigenvalues)


def karhunen_loeve(points: np.ndarray, weights: np.ndarray, *, std: float,
                   correlation_length: float, kernel: str = "exponential",
                   variance_share: float = 0.95) -> KarhunenLoeve:
    """The expansion on ``points`` (`n`) with quadrature ``weights`` (`n`).

    Truncated to the fewest terms that keep ``variance_share`` of the variance.
    """
    x = np.asarray(points, dtype=float)
    w = np.asarray(weights, dtype=float)
    if not (std > 0 and correlation_length > 0 and 0 < variance_share <= 1):
        raise ValueError("expected std > 0, correlation_length > 0, 0 < variance_share <= 1")
    root = np.sqrt(w)
    R = correlation(kernel, x[:, None] - x[None, :], correlation_length)
    values, vectors = eigh(root[:, None] * R * root[None, :])
    order = np.argsort(values)[::-1]
    values = np.clip(values[order], 0.0, None)
    modes = vectors[:, order] / root[:, None]  # phi_k at the points, int phi^2 = 1
    ramp = 1.0 + (x - x.min()) / max(np.ptp(x), 1e-300)
    modes = modes * np.where((w * ramp) @ modes < 0, -1.0, 1.0)[None, :]
    total = float(w.sum())
    share = np.cumsum(values) / total
    m = int(np.searchsorted(share, variance_share * (1 - 1e-12))) + 1
    m = min(m, values.size)
    return KarhunenLoeve(x, w, kernel, float(correlation_length), float(std), values[:m],
                         modes[:, :m], values, total)


def exponential_eigenvalues(length: float, domain: float, count: int) -> np.ndarray:
    """The exact ``count`` largest eigenvalues of ``exp(-|x - y| / length)``.

    On an interval of length ``domain`` (Ghanem and Spanos 1991, section 2.3.3): with
    ``c = 1 / length`` and ``a = domain / 2``, ``lambda = 2 c / (omega^2 + c^2)`` for
    the roots of ``c - omega tan(omega a) = 0`` (even modes) and
    ``omega + c tan(omega a) = 0`` (odd modes), one in each branch of the tangent.
    """
    c, a = 1.0 / length, domain / 2.0
    omegas = []
    for j in range(count):
        lo, hi = j * np.pi / a, (j + 0.5) * np.pi / a  # even: in (j pi, (j + 1/2) pi) / a
        omegas.append(brentq(lambda w: c * np.cos(w * a) - w * np.sin(w * a),
                             lo + 1e-12, hi - 1e-12))
        lo, hi = (j + 0.5) * np.pi / a, (j + 1) * np.pi / a  # odd
        omegas.append(brentq(lambda w: w * np.cos(w * a) + c * np.sin(w * a),
                             lo + 1e-12, hi - 1e-12))
    omega = np.sort(np.array(omegas))[:count]
    return 2 * c / (omega**2 + c**2)
