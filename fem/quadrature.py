"""Gauss-Legendre rules on the reference element ``xi in [0, 1]``."""

from functools import cache

import numpy as np


@cache
def gauss_legendre(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Points and weights of the ``n``-point rule on ``[0, 1]``, exact to degree ``2n - 1``.

    Returns ``(xi, w)``, both `n_quad` float64; the weights sum to 1.

    >>> xi, w = gauss_legendre(2)
    >>> float(w.sum()), round(float(w @ xi**3), 15)  # ∫ xi^3 on [0, 1] = 1/4
    (1.0, 0.25)
    """
    x, w = np.polynomial.legendre.leggauss(n)
    return (x + 1.0) / 2.0, w / 2.0


def points_for_degree(p: int) -> int:
    """Points that integrate every element integrand exactly for shape degree ``p``.

    The richest integrand is ``coefficient x N^T N`` with ``N`` of degree ``p`` and a
    coefficient that is at most linear within an element (axial force, normal force
    slope), degree ``2p + 1``: ``p + 1`` points are exact to ``2p + 1``; one more
    point covers quadratic coefficients too.
    """
    return p + 2


@cache
def element_rule(p: int, split: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """The element rule for degree ``p``.

    Gauss on ``[0, 1]``, or with ``split`` one Gauss rule on each half, exact for
    coefficients that are polynomial on each half (a kink or jump at the element centre,
    as the spec's aerodynamic radius profile has).
    """
    xi, w = gauss_legendre(points_for_degree(p))
    if not split:
        return xi, w
    return np.concatenate([xi / 2, 0.5 + xi / 2]), np.concatenate([w / 2, w / 2])
