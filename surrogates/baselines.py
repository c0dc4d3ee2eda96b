"""Reference regressors fitted to the same runs: a quadratic response surface and a
Gaussian process (scikit-learn), both on standardised inputs."""

import numpy as np


def quadratic_design(z: np.ndarray) -> np.ndarray:
    n, d = z.shape
    i, j = np.triu_indices(d)
    return np.column_stack([np.ones(n), z, z[:, i] * z[:, j]])


class QuadraticSurface:
    """Least-squares full quadratic in the standardised parameters."""

    def fit(self, z: np.ndarray, y: np.ndarray) -> "QuadraticSurface":
        self.coef, *_ = np.linalg.lstsq(quadratic_design(z), y, rcond=None)
        return self

    def predict(self, z: np.ndarray) -> np.ndarray:
        return quadratic_design(z) @ self.coef


HYPER_ROWS = 400
"""Runs the GP's hyperparameters are fitted on (a random subset, when there are more)."""
FIT_ROWS = 2000
"""Runs the GP is conditioned on at most (a random subset): its cost stays bounded."""


def gaussian_process(z: np.ndarray, y: np.ndarray, *, seed: int = 0):
    """A GP with an anisotropic Matern-5/2 kernel and a noise term: hyperparameters by
    maximum likelihood (one restart) on :data:`HYPER_ROWS` of the runs drawn at random,
    then conditioned on all of them (at most :data:`FIT_ROWS`). On the default
    campaign's 850 runs this takes 3.7 s instead of 38.6 s (hyperparameters from all
    850, three restarts) and its held-out RMSE is 2.53e-4 instead of 2.67e-4
    (docs/performance.md): the likelihood of a few hundred runs fixes the length
    scales as well."""
    from sklearn.gaussian_process import GaussianProcessRegressor
    from sklearn.gaussian_process.kernels import ConstantKernel, Matern, WhiteKernel

    d = z.shape[1]
    kernel = ConstantKernel(1.0) * Matern(length_scale=np.full(d, 2.0),
                                          length_scale_bounds=(1e-2, 1e3), nu=2.5) \
        + WhiteKernel(1e-6, noise_level_bounds=(1e-12, 1e-1))
    rng = np.random.default_rng(seed)
    hyper = rng.choice(y.size, HYPER_ROWS, replace=False) if y.size > HYPER_ROWS else slice(None)
    rows = rng.choice(y.size, FIT_ROWS, replace=False) if y.size > FIT_ROWS else slice(None)
    gp = GaussianProcessRegressor(kernel, normalize_y=True, n_restarts_optimizer=1,
                                  random_state=seed)
    import warnings

    from sklearn.exceptions import ConvergenceWarning
    with warnings.catch_warnings():  # a parameter without effect drives its length scale
        warnings.simplefilter("ignore", ConvergenceWarning)  # to the bound: expected
        gp.fit(z[hyper], y[hyper])
    return GaussianProcessRegressor(gp.kernel_, normalize_y=True, optimizer=None).fit(
        z[rows], y[rows])
