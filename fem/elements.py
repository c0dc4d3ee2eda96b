"""h-p beam element: Hermite cubic plus hierarchical interior modes.

Local degrees of freedom of one element, in order::

    [w_1, w_x_1, w_2, w_x_2, b_4, ..., b_p]

``w_1, w_x_1`` are the displacement and slope at the element's first node, ``w_2,
w_x_2`` at its second, and ``b_k`` (``k = 4..p``) the amplitude of the interior mode
``xi^2 (1 - xi)^2 P_{k-4}(2 xi - 1)``, which vanishes with its slope at both nodes, so
raising ``p`` refines an element without remeshing and keeps the nodal degrees of
freedom conforming (C1) between elements. ``p = 3`` is the paper's element (eq 44).

On the reference element ``xi = x / L in [0, 1]`` the slope functions carry a factor
``L``; :func:`reference_basis` returns the ``xi``-derivatives without it and
:func:`dof_scale` gives the per-dof factor, so that the physical derivatives are
``d^a N / dx^a = H_a(xi) * scale / L^a``.
"""

from functools import cache

import numpy as np
from numpy.polynomial import Polynomial
from numpy.polynomial.legendre import Legendre

P_MIN, P_MAX = 3, 8


def n_local(p: int) -> int:
    """Local degrees of freedom of an element of degree ``p``: 4 nodal plus ``p - 3``."""
    return 4 + (p - 3)


@cache
def shape_polynomials(p: int) -> tuple[Polynomial, ...]:
    """The ``n_local(p)`` shape functions as polynomials in ``xi``, slope factor ``L`` left out."""
    if not P_MIN <= p <= P_MAX:
        raise ValueError(f"p: expected an integer in {P_MIN}..{P_MAX}, got {p!r}")
    xi = Polynomial([0.0, 1.0])
    hermite = (
        1 - 3 * xi**2 + 2 * xi**3,
        xi * (xi - 1) ** 2,
        3 * xi**2 - 2 * xi**3,
        xi * (xi**2 - xi),
    )
    bubble = xi**2 * (1 - xi) ** 2
    interior = tuple(
        bubble * Legendre.basis(k).convert(kind=Polynomial)(2 * xi - 1) for k in range(p - 3)
    )
    return hermite + interior


def reference_basis(p: int, xi: np.ndarray, order: int) -> np.ndarray:
    """``d^order N / d xi^order`` at points ``xi``: `n_quad x n_local` float64.

    The Hermite functions interpolate the end values and slopes; the interior
    (bubble) functions vanish at both ends with their slopes.

    >>> reference_basis(5, np.array([0.0, 1.0]), 0).round(12).tolist()
    [[1.0, 0.0, 0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]]
    >>> reference_basis(5, np.array([0.0, 1.0]), 1).round(12).tolist()
    [[0.0, 1.0, 0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0, 0.0, 0.0]]
    """
    return np.stack([poly.deriv(order)(xi) if order else poly(xi)
                     for poly in shape_polynomials(p)], axis=-1)


def slope_dofs(p: int) -> np.ndarray:
    """Boolean mask of the local dofs whose shape function carries the factor ``L``."""
    mask = np.zeros(n_local(p), dtype=bool)
    mask[[1, 3]] = True
    return mask
