"""Failure probability from the surrogate, verified by the finite element model.

``P(onset < M_req)`` from ``n`` (default 10^6) surrogate samples of the campaign's
distributions. Samples whose 95 % prediction interval lies wholly below ``M_req``
count as failed, wholly above as safe; the rest (the interval straddles ``M_req``)
is the band where surrogate error could flip the verdict. A random subset of the
band (all of it if small) is run through the finite element model, and the band's
failure share is estimated from those runs:

    p = p_below + p_band * k / m

so surrogate error inside the band cannot bias the estimate. The interval combines
the Clopper-Pearson interval of ``k / m`` with the binomial error of the surrogate
sample fractions.
"""

from collections.abc import Callable

import numpy as np
import pandas as pd

from uq.distributions import transform
from uq.estimators import clopper_pearson
from uq.sampling import unit_design

Z95 = 1.959963984540054


def draw(config, n: int, seed: int) -> pd.DataFrame:
    """``n`` Monte Carlo samples of the campaign's parameter distributions."""
    u = unit_design("mc", n, len(config.names), seed=seed)
    return pd.DataFrame(transform(u, list(config.parameters.values()),
                                  config.correlation_matrix()), columns=config.names)


def surrogate_failure_probability(model, config, *, n: int = 10**6, seed: int = 1,
                                  verify: Callable[[pd.DataFrame], np.ndarray] | None = None,
                                  max_verify: int = 256) -> dict:
    """The verified estimate; ``verify(frame) -> onset Mach`` runs the FE model
    (censored runs returned as +inf or their censoring Mach above ``M_req``)."""
    m_req = config.m_req
    frame = draw(config, n, seed)
    pred = model.predict(frame)
    mean, std = pred["onset_mean"].to_numpy(), pred["onset_std"].to_numpy()
    below = mean + Z95 * std < m_req
    band = ~below & (mean - Z95 * std <= m_req)
    p_below, p_band = float(below.mean()), float(band.mean())
    out = {"n": n, "m_req": m_req, "p_surrogate": float((mean < m_req).mean()),
           "p_below": p_below, "p_band": p_band, "band_samples": int(band.sum()),
           "out_of_domain": float(pred["out_of_domain"].mean())}
    mc = Z95 * np.sqrt(max(p_below * (1 - p_below), 1 / n) / n)
    if verify is None or not band.any():
        out.update(verified=0, band_failed=0, p_failure=p_below if not band.any() else None,
                   p_failure_ci=[max(0.0, p_below - mc), min(1.0, p_below + p_band + mc)])
        return out
    rng = np.random.default_rng(seed + 1)
    index = np.flatnonzero(band)
    pick = index if index.size <= max_verify else rng.choice(index, max_verify, replace=False)
    onset = np.asarray(verify(frame.iloc[pick].reset_index(drop=True)), dtype=float)
    k, m = int(np.sum(onset < m_req)), int(pick.size)
    low, high = clopper_pearson(k, m)
    p = p_below + p_band * k / m
    mc_band = Z95 * np.sqrt(max(p_band * (1 - p_band), 1 / n) / n)
    out.update(verified=m, band_failed=k, p_failure=float(p),
               p_failure_ci=[max(0.0, p_below + p_band * low - mc - mc_band),
                             min(1.0, p_below + p_band * high + mc + mc_band)])
    return out
