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


def gaussian_process(z: np.ndarray, y: np.ndarray, *, seed: int = 0):
    """A GP with an anisotropic Matern-5/2 kernel and a noise term, hyperparameters by
    maximum likelihood (3 restarts)."""
    from sklearn.gaussian_process import GaussianProcessRegressor
    from sklearn.gaussian_process.kernels import ConstantKernel, Matern, WhiteKernel

    d = z.shape[1]
    kernel = ConstantKernel(1.0) * Matern(length_scale=np.full(d, 2.0),
                                          length_scale_bounds=(1e-2, 1e3), nu=2.5) \
        + WhiteKernel(1e-6, noise_level_bounds=(1e-12, 1e-1))
    gp = GaussianProcessRegressor(kernel, normalize_y=True, n_restarts_optimizer=3,
                                  random_state=seed)
    import warnings

    from sklearn.exceptions import ConvergenceWarning
    with warnings.catch_warnings():  # a parameter without effect drives its length scale
        warnings.simplefilter("ignore", ConvergenceWarning)  # to the bound: expected
        return gp.fit(z, y)
