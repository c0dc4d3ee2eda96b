"""Active learning: finite element runs where the ensemble is unsure near ``M_req``.

Candidates are drawn from the campaign's distributions; each is scored by
``sigma * phi((mu - M_req) / sigma)`` (large where the prediction interval is wide
and close to the failure threshold), and the best ``budget`` candidates, kept
apart from one another in standardised space, are run through the finite element
model as a campaign of their own in ``DIR/refine/round-K``. The surrogate is then
retrained on every run so far.
"""

from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

from uq.reliability import draw


def select(model, config, budget: int, *, pool: int = 20000, seed: int = 11) -> pd.DataFrame:
    """The ``budget`` candidates to run: `budget` rows with the parameter columns."""
    candidates = draw(config, pool, seed)
    pred = model.predict(candidates)
    mu, sigma = pred["onset_mean"].to_numpy(), np.maximum(pred["onset_std"].to_numpy(), 1e-9)
    score = sigma * stats.norm.pdf((mu - config.m_req) / sigma)
    z = model.domain.standardise(candidates[list(model.domain.names)].to_numpy())
    chosen: list[int] = []
    spacing = 0.05 * np.sqrt(z.shape[1])
    for i in np.argsort(-score):
        if len(chosen) == budget:
            break
        if chosen and np.min(np.linalg.norm(z[chosen] - z[i], axis=1)) < spacing:
            continue
        chosen.append(int(i))
    return candidates.iloc[chosen].reset_index(drop=True)


def rounds(campaign_path: Path) -> list[Path]:
    base = Path(campaign_path) / "refine"
    return sorted(p for p in base.glob("round-*") if (p / "manifest.json").is_file())
