"""The ensemble of :mod:`surrogates.ensemble` evaluated in NumPy: inference without
PyTorch (a query loads no more than NumPy and the weights)."""

import numpy as np

PARAMETERS = ("w1", "b1", "w2", "b2", "w3", "b3", "wq")


def forward(weights: dict, z: np.ndarray) -> np.ndarray:
    """:meth:`Ensemble.forward` in NumPy, for inference without PyTorch: ``weights`` by
    the names of :data:`PARAMETERS` (arrays of the module's shapes), ``z``: `n x d`;
    returns `members x n x 2` in the weights' dtype."""
    w = {name: weights[name] for name in PARAMETERS}
    z = np.asarray(z, dtype=w["w1"].dtype)
    h = np.tanh(np.matmul(z, w["w1"]) + w["b1"])
    h = np.tanh(np.matmul(h, w["w2"]) + w["b2"])
    out = np.matmul(h, w["w3"]) + w["b3"]  # members x n x 2
    d = z.shape[1]
    i, j = np.triu_indices(d)
    features = np.concatenate([np.ones((z.shape[0], 1), dtype=z.dtype), z, z[:, i] * z[:, j]],
                              axis=1)
    trend = (features @ w["wq"][..., 0].T).T  # members x n
    out[..., 0] += trend
    return out
