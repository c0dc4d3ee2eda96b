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
    renormalised: bool = False

    @property
    def terms(self) -> int:
        """The number of retained terms ``m``."""
        return int(self.eigenvalues.size)

    @property
    def retained_share(self) -> float:
        """``sum_{k <= m} lambda_k / trace``: the share of the variance kept."""
        return float(self.eigenvalues.sum() / self.total)

    def field(self, xi: np.ndarray) -> np.ndarray:
        """``std g(x_i)`` for coefficients ``xi`` (`N x m`, or `m`): `N x n` (or `n`).

        Renormalised, each point's value is divided by the square root of its retained
        share, so that its variance is ``std**2`` again.
        """
        xi = np.asarray(xi, dtype=float)
        if xi.shape[-1] != self.terms:
            raise ValueError(f"xi: expected {self.terms} coefficients per sample, "
                             f"got {xi.shape[-1]}")
        return self.std * (xi * np.sqrt(self.eigenvalues)) @ self.scaled_modes.T

    @property
    def retained_pointwise(self) -> np.ndarray:
        """Each point's retained share of the unit variance (`n`).

        Before any renormalisation: ``sum_k lambda_k phi_k(x_i)^2``.
        """
        return self.modes**2 @ self.eigenvalues

    @property
    def scaled_modes(self) -> np.ndarray:
        """The modes as the field uses them (`n x m`).

        Divided pointwise by the square root of the retained share when renormalised.
        """
        if not self.renormalised:
            return self.modes
        return self.modes / np.sqrt(self.retained_pointwise)[:, None]

    def pointwise_variance(self) -> np.ndarray:
        """Variance of the field at each point: `n` (``std**2`` when renormalised)."""
        return self.std**2 * (self.scaled_modes**2 @ self.eigenvalues)


GAUSS_POINTS = 6
"""Gauss-Legendre points per cell for the cells' covariance (off the diagonal)."""


def cell_covariance(edges: np.ndarray, kernel: str, length: float) -> np.ndarray:
    """``B_ij = int_i int_j rho(x - y) dy dx`` over cells ``[e_i, e_i+1]`` (`n x n`).

    Off the diagonal the kernel is smooth on each pair of cells: Gauss-Legendre with
    :data:`GAUSS_POINTS` points each way. On it the exponential kernel has its kink at
    ``x = y``, integrated exactly: ``2 l h - 2 l^2 (1 - exp(-h / l))``; the
    squared-exponential one is smooth there too.
    """
    e = np.asarray(edges, dtype=float)
    h, centre = np.diff(e), (e[:-1] + e[1:]) / 2
    g, w = np.polynomial.legendre.leggauss(GAUSS_POINTS)
    x = (centre[:, None] + h[:, None] / 2 * g[None]).ravel()
    wx = (h[:, None] / 2 * w[None]).ravel()
    R = correlation(kernel, x[:, None] - x[None, :], length)
    n = h.size
    B = (wx[:, None] * R * wx[None, :]).reshape(n, GAUSS_POINTS, n, GAUSS_POINTS).sum((1, 3))
    if kernel == "exponential":
        np.fill_diagonal(B, 2 * length * h - 2 * length**2 * -np.expm1(-h / length))
    return B


def karhunen_loeve(points: np.ndarray, weights: np.ndarray, *, std: float,
                   correlation_length: float, kernel: str = "exponential",
                   variance_share: float = 0.95, edges: np.ndarray | None = None
                   ) -> KarhunenLoeve:
    """The expansion on ``points`` (`n`) with quadrature ``weights`` (`n`).

    Truncated to the fewest terms that keep ``variance_share`` of the variance. With
    ``edges`` (`n + 1`, the cells whose centres and lengths are ``points`` and
    ``weights``) the field is constant on each cell and its expansion the Galerkin one
    of those cells: ``B d = lambda W d`` with :func:`cell_covariance` ``B`` and
    ``W = diag(weights)``, the kernel integrated over the cells instead of taken at
    their centres (on 0.72 m cells, a 1 m exponential correlation's first eigenvalue
    2e-4 low instead of 4 % high); the cells' values are then the field's averages.
    """
    x = np.asarray(points, dtype=float)
    w = np.asarray(weights, dtype=float)
    if not (std > 0 and correlation_length > 0 and 0 < variance_share <= 1):
        raise ValueError("expected std > 0, correlation_length > 0, 0 < variance_share <= 1")
    root = np.sqrt(w)
    if edges is None:  # Nystroem on the points
        R = correlation(kernel, x[:, None] - x[None, :], correlation_length)
        values, vectors = eigh(root[:, None] * R * root[None, :])
    else:
        B = cell_covariance(edges, kernel, correlation_length)
        values, vectors = eigh(B / root[:, None] / root[None, :])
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
