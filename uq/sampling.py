"""Designs on the unit cube: plain Monte Carlo, Latin hypercube, scrambled Sobol.

``seed`` is an ``int`` or a ``numpy.random.Generator``; the same seed gives the same
design, whatever runs it afterwards.
"""

import warnings

import numpy as np
from scipy.stats import qmc

METHODS = ("mc", "lhs", "sobol")


def unit_design(method: str, n: int, d: int, *, seed: int | np.random.Generator) -> np.ndarray:
    """``n`` points in ``(0, 1)^d``: `n x d` float64.

    Parameters
    ----------
    method : str
        ``"mc"`` (independent uniforms), ``"lhs"`` (Latin hypercube) or ``"sobol"``
        (scrambled Sobol' sequence).
    n, d : int
        Number of points and dimension.
    seed : int or numpy.random.Generator
        The stream.

    Examples
    --------
    >>> u = unit_design("lhs", 4, 2, seed=0)
    >>> u.shape, bool(((u > 0) & (u < 1)).all())
    ((4, 2), True)
    >>> sorted((u[:, 0] * 4).astype(int).tolist())  # one point per stratum
    [0, 1, 2, 3]
    """
    rng = np.random.default_rng(seed)
    if method == "mc":
        return rng.random((n, d))
    if method == "lhs":
        return qmc.LatinHypercube(d, seed=rng).random(n)
    if method == "sobol":
        sampler = qmc.Sobol(d, scramble=True, seed=rng)
        with warnings.catch_warnings():  # n need not be a power of 2 here
            warnings.simplefilter("ignore", UserWarning)
            return sampler.random(n)
    raise ValueError(f"design.method: expected one of {', '.join(METHODS)}, got {method!r}")
