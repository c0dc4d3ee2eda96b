"""Failure probability from a surrogate, verified by the expensive model near the limit.

``P(onset < M_req)`` from ``n`` (default 10^6) model samples of an input space.
Samples whose 95 % prediction interval lies wholly below ``M_req`` count as failed,
wholly above as safe; the rest (the interval straddles ``M_req``) is the band where
model error could flip the verdict. A random subset of the band (all of it if small)
is run through ``verify`` (the finite element model, in ``workflows``), and the band's
failure share is estimated from those runs:

    p = p_below + p_band * k / m

so model error inside the band cannot bias the estimate. The interval combines the
Clopper-Pearson interval of ``k / m`` with the binomial error of the sample fractions.
"""

from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np

from uq.estimators import clopper_pearson
from uq.model import Z95, Model
from uq.space import InputSpace


@dataclass(frozen=True)
class VerifiedEstimate:
    """The verified estimate and how it was made.

    ``p_failure`` (``None`` when a band remains and nothing was verified) with
    ``p_failure_ci``; ``p_surrogate``: the model's own share below ``M_req``;
    ``p_below``, ``p_band``: shares wholly below and straddling; ``band_samples``,
    ``verified``, ``band_failed``: counts; ``out_of_domain``: share of samples outside
    the model's domain (``nan`` if it does not say).
    """

    n: int
    m_req: float
    p_surrogate: float
    p_below: float
    p_band: float
    band_samples: int
    out_of_domain: float
    verified: int
    band_failed: int
    p_failure: float | None
    p_failure_ci: tuple[float, float]

    def as_dict(self) -> dict:
        """The estimate as a JSON-ready mapping."""
        d = asdict(self)
        d["p_failure_ci"] = list(self.p_failure_ci)
        return d


def surrogate_failure_probability(model: Model, space: InputSpace, m_req: float, *,
                                  n: int = 10**6, seed: int | np.random.Generator = 1,
                                  verify: Callable[[np.ndarray], np.ndarray] | None = None,
                                  max_verify: int = 256) -> VerifiedEstimate:
    """The verified estimate from ``n`` Monte Carlo samples of ``space``.

    Parameters
    ----------
    model : uq.model.Model
        The surrogate: ``predict(x)`` with a mean and standard deviation per row.
    space : uq.space.InputSpace
        The uncertain inputs the samples are drawn from.
    m_req : float
        The Mach number the vehicle must fly through.
    n : int
        Monte Carlo samples of the surrogate.
    seed : int or numpy.random.Generator
        The stream of the samples and of the band's verified subset.
    verify : callable, optional
        ``verify(x) -> onset Mach`` (``x``: `m x d` in ``space.names`` order) runs the
        expensive model; censored runs come back as +inf or their censoring Mach
        above ``m_req``. Without it, the band is bounded but not resolved.
    max_verify : int
        At most this many band samples are verified.

    Returns
    -------
    VerifiedEstimate
        The surrogate's estimate, the samples its 95 % band cannot decide, and the
        estimate with the band verified.
    """
    rng = np.random.default_rng(seed)
    x = space.sample(n, method="mc", seed=rng)
    pred = model.predict(x)
    mean, std = np.asarray(pred.mean, dtype=float), np.asarray(pred.std, dtype=float)
    below = mean + Z95 * std < m_req
    band = ~below & (mean - Z95 * std <= m_req)
    p_below, p_band = float(below.mean()), float(band.mean())
    common = {"n": n, "m_req": m_req, "p_surrogate": float((mean < m_req).mean()),
              "p_below": p_below, "p_band": p_band, "band_samples": int(band.sum()),
              "out_of_domain": float(np.mean(pred.out_of_domain))}
    mc = Z95 * np.sqrt(max(p_below * (1 - p_below), 1 / n) / n)
    if verify is None or not band.any():
        return VerifiedEstimate(**common, verified=0, band_failed=0,
                                p_failure=p_below if not band.any() else None,
                                p_failure_ci=(max(0.0, p_below - mc),
                                              min(1.0, p_below + p_band + mc)))
    index = np.flatnonzero(band)
    pick = index if index.size <= max_verify else rng.choice(index, max_verify, replace=False)
    onset = np.asarray(verify(x[pick]), dtype=float)
    k, m = int(np.sum(onset < m_req)), int(pick.size)
    low, high = clopper_pearson(k, m)
    mc_band = Z95 * np.sqrt(max(p_band * (1 - p_band), 1 / n) / n)
    return VerifiedEstimate(
        **common, verified=m, band_failed=k, p_failure=float(p_below + p_band * k / m),
        p_failure_ci=(max(0.0, p_below + p_band * low - mc - mc_band),
                      min(1.0, p_below + p_band * high + mc + mc_band)))
