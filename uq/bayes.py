"""Bayesian updating of uncertain inputs: posterior samples and their diagnostics.

Also importance reweighting of prior samples.

The posterior is sampled in the prior's standard normal space (``z``, the
:class:`uq.space.InputSpace` transform): the prior there is ``N(0, I)`` whatever the
marginals and copula, so the sampler sees a well-scaled target ``log p(z) = -|z|^2 / 2
+ log L(x(z))``. :func:`sample_posterior` runs an affine-invariant ensemble sampler
(``emcee``) whose walkers are evaluated as one batch by the likelihood (one call per
step), started from prior draws resampled by their likelihood, and extends the run
until every input's effective sample size reaches its target. The diagnostics
(:func:`diagnostics`) are ArviZ's: the rank-normalised bulk effective sample size and
split R-hat over the walkers' chains after burn-in.

:func:`reweight` is the other route: self-normalised importance weights of prior
samples by their likelihood, with Kish's effective sample size ``(sum w)^2 / sum w^2``.

>>> import numpy as np
>>> from uq.distributions import Normal
>>> from uq.space import InputSpace
>>> space = InputSpace(("a",), (Normal(dist="normal", mean=0.0, std=1.0),))
>>> like = lambda x: -0.5 * ((x[:, 0] - 1.0) / 1.0) ** 2  # one observation 1, std 1
>>> post = sample_posterior(like, space, seed=1, target_ess=400)
>>> bool(abs(post.values[:, 0].mean() - 0.5) < 0.1)  # conjugate: mean 1/2, var 1/2
True
"""

import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from uq.space import InputSpace

LogLikelihood = Callable[[np.ndarray], np.ndarray]  # values `n x d` -> `n` (-inf: none)


@dataclass(frozen=True)
class Posterior:
    """Posterior samples and how they were obtained.

    ``z``: the walkers' chains after burn-in in standard normal space (`steps x walkers
    x d`); ``values``: the same flattened to `steps * walkers x d` in the inputs' units
    (step-major); ``log_likelihood`` of each (`steps * walkers`); ``acceptance``: each
    walker's acceptance rate over the whole run (`walkers`); ``ess``, ``rhat``: per
    input (:func:`diagnostics`); ``evaluations``: likelihood evaluations in all;
    ``burn``: steps discarded; ``converged``: every input's ``ess`` reached the target
    and its R-hat is below :data:`RHAT_LIMIT`.
    """

    names: tuple[str, ...]
    z: np.ndarray
    values: np.ndarray
    log_likelihood: np.ndarray
    acceptance: np.ndarray
    ess: np.ndarray
    rhat: np.ndarray
    evaluations: int
    burn: int
    converged: bool


RHAT_LIMIT = 1.05


def diagnostics(chains: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """ArviZ's bulk effective sample size and rank-normalised split R-hat per input.

    ``chains``: `steps x walkers x d`; returns two arrays of `d`.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)  # ArviZ's notice of its refactor
        import arviz

        draws = np.moveaxis(np.asarray(chains, dtype=float), 0, 1)  # chain x draw x d
        ess = np.array([float(arviz.ess(draws[:, :, j])) for j in range(draws.shape[2])])
        rhat = np.array([float(arviz.rhat(draws[:, :, j])) for j in range(draws.shape[2])])
    return ess, rhat


def sample_posterior(log_likelihood: LogLikelihood, space: InputSpace, *, seed: int,
                     walkers: int | None = None, target_ess: float = 400.0,
                     burn: int = 200, block: int = 200, max_steps: int = 20000,
                     progress: Callable[[int, float], None] | None = None) -> Posterior:
    """Posterior samples of ``space``'s inputs under ``log_likelihood`` (batched).

    ``walkers`` default ``max(16, 4 d)``, started at prior draws resampled by their
    likelihood (``20 walkers`` draws) with a small spread; ``burn`` steps are run and
    discarded, then blocks of ``block`` steps until the smallest effective sample size
    reaches ``target_ess`` and every R-hat is below :data:`RHAT_LIMIT` (or
    ``max_steps`` in all: then ``converged`` is false). ``progress(steps, min_ess)``
    is called after each block.
    """
    import emcee

    if max_steps <= burn:
        raise ValueError(f"max_steps: expected more than the {burn} burn-in steps, got "
                         f"{max_steps}")
    d = space.dimension
    walkers = max(16, 4 * d) if walkers is None else int(walkers)
    rng = np.random.default_rng(seed)

    def log_prob(z: np.ndarray) -> np.ndarray:
        z = np.atleast_2d(z)
        out = -0.5 * np.sum(z * z, axis=1)
        finite = np.all(np.isfinite(z), axis=1)
        like = np.full(z.shape[0], -np.inf)
        if finite.any():
            like[finite] = np.asarray(log_likelihood(space.from_standard_normal(z[finite])),
                                      dtype=float)
        return np.where(np.isfinite(like), out + like, -np.inf)

    start = _start(log_prob, rng, walkers, d)
    sampler = emcee.EnsembleSampler(walkers, d, log_prob, vectorize=True)
    sampler.random_state = np.random.RandomState(int(rng.integers(2**31))).get_state()
    with np.errstate(over="ignore", invalid="ignore"):
        state = sampler.run_mcmc(start, burn)
        sampler.reset()
        steps, ess, rhat = 0, np.zeros(d), np.full(d, np.inf)
        while steps + burn < max_steps:
            state = sampler.run_mcmc(state, min(block, max_steps - burn - steps))
            steps = sampler.iteration
            ess, rhat = diagnostics(sampler.get_chain())
            if progress is not None:
                progress(steps + burn, float(ess.min()))
            if ess.min() >= target_ess and rhat.max() < RHAT_LIMIT:
                break
    chain = sampler.get_chain()
    flat = chain.reshape(-1, d)
    like = sampler.get_log_prob().reshape(-1) + 0.5 * np.sum(flat * flat, axis=1)
    converged = bool(ess.min() >= target_ess and rhat.max() < RHAT_LIMIT)
    return Posterior(space.names, chain, space.from_standard_normal(flat), like,
                     np.asarray(sampler.acceptance_fraction, dtype=float), ess, rhat,
                     evaluations=20 * walkers + walkers * (burn + steps), burn=burn,
                     converged=converged)


def _start(log_prob: Callable[[np.ndarray], np.ndarray], rng: np.random.Generator,
           walkers: int, d: int) -> np.ndarray:
    """Walkers at prior draws resampled by their posterior density, jittered.

    Distinct points, as the stretch move needs.
    """
    z = rng.standard_normal((20 * walkers, d))
    lp = log_prob(z)
    if not np.isfinite(lp).any():
        raise ValueError("log_likelihood: no finite value at any of the prior draws")
    w = np.exp(lp - lp[np.isfinite(lp)].max())
    w = np.where(np.isfinite(w), w, 0.0)
    pick = rng.choice(z.shape[0], size=walkers, p=w / w.sum())
    spread = np.std(z[pick], axis=0) + 1e-3
    return z[pick] + 0.1 * spread * rng.standard_normal((walkers, d))


@dataclass(frozen=True)
class Reweighted:
    """Prior samples reweighted to the posterior.

    ``weights``: normalised (`n`, summing to one); ``ess``: Kish's effective sample size.
    """

    weights: np.ndarray
    ess: float

    def mean(self, values: np.ndarray) -> np.ndarray:
        """Posterior mean of ``values`` (`n [x d]`)."""
        return np.tensordot(self.weights, np.asarray(values, dtype=float), axes=1)

    def std(self, values: np.ndarray) -> np.ndarray:
        """Posterior standard deviation of ``values`` (`n [x d]`)."""
        values = np.asarray(values, dtype=float)
        m = self.mean(values)
        return np.sqrt(np.tensordot(self.weights, (values - m) ** 2, axes=1))

    def quantile(self, values: np.ndarray, q: "float | np.ndarray") -> np.ndarray:
        """Weighted quantiles ``q`` of one input's ``values`` (`n`)."""
        order = np.argsort(values)
        cdf = np.cumsum(self.weights[order])
        return np.interp(np.asarray(q, dtype=float), cdf - self.weights[order] / 2,
                         np.asarray(values, dtype=float)[order])


def reweight(log_likelihood: np.ndarray) -> Reweighted:
    """Self-normalised importance weights of prior samples by their likelihood.

    ``log_likelihood``: `n` (``-inf`` or NaN: weight zero).
    """
    ll = np.asarray(log_likelihood, dtype=float)
    ok = np.isfinite(ll)
    if not ok.any():
        return Reweighted(np.zeros(ll.size), 0.0)
    w = np.where(ok, np.exp(np.where(ok, ll, 0.0) - ll[ok].max()), 0.0)
    w = w / w.sum()
    return Reweighted(w, float(1.0 / np.sum(w * w)))


def summary(values: np.ndarray, weights: np.ndarray | None = None) -> dict[str, float]:
    """Mean, standard deviation and 5/50/95 % quantiles of one input's samples (`n`).

    Weighted when ``weights`` are given.
    """
    values = np.asarray(values, dtype=float)
    if weights is None:
        q = np.quantile(values, (0.05, 0.5, 0.95))
        return {"mean": float(values.mean()), "std": float(values.std(ddof=1)),
                "q05": float(q[0]), "q50": float(q[1]), "q95": float(q[2])}
    r = Reweighted(np.asarray(weights, dtype=float), 0.0)
    q = r.quantile(values, (0.05, 0.5, 0.95))
    return {"mean": float(r.mean(values)), "std": float(r.std(values)),
            "q05": float(q[0]), "q50": float(q[1]), "q95": float(q[2])}
