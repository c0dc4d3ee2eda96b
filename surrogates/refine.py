"""Active learning: where the ensemble is unsure near ``M_req``, the next runs.

Candidates are drawn from the input space; each is scored by
``sigma * phi((mu - M_req) / sigma)`` (large where the prediction interval is wide
and close to the failure threshold), and the best ``budget`` candidates, kept apart
from one another in standardised space, are returned to be run through the finite
element model (:mod:`workflows.studies.surrogate_jobs` stores them as a campaign of their
own, ``DIR/refine/round-K``).
"""

import numpy as np
from scipy import stats

from uq.space import InputSpace


def select(model, space: InputSpace, m_req: float, budget: int, *, pool: int = 20000,
           seed: int | np.random.Generator = 11) -> np.ndarray:
    """The ``budget`` candidates to run: `budget x d`, columns in ``space.names`` order."""
    candidates = space.sample(pool, method="mc", seed=seed)
    pred = model.predict(candidates)
    mu, sigma = np.asarray(pred.mean), np.maximum(np.asarray(pred.std), 1e-9)
    score = sigma * stats.norm.pdf((mu - m_req) / sigma)
    z = model.domain.standardise(candidates)
    chosen: list[int] = []
    spacing = 0.05 * np.sqrt(z.shape[1])
    for i in np.argsort(-score):
        if len(chosen) == budget:
            break
        if chosen and np.min(np.linalg.norm(z[chosen] - z[i], axis=1)) < spacing:
            continue
        chosen.append(int(i))
    return candidates[chosen]
