"""The ensemble of :mod:`surrogates.ensemble` evaluated in NumPy: inference without
PyTorch (a query loads no more than NumPy and the weights).

:func:`forward` is the network as written; :func:`fast_forward` the same network with
each ``tanh`` as ``2 sigmoid(2 a) - 1`` and the affine parts folded into the weights
(:func:`folded`), so that a hidden unit costs an ``exp``, an addition and a reciprocal
instead of a ``tanh``, about half its time on x86: equal to round-off
(tests/surrogates/test_ensemble.py).
"""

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
    out[..., 0] += _trend(w, z)
    return out


def _trend(w: dict, z: np.ndarray) -> np.ndarray:
    """The quadratic term ``q(z) . w_q``: `members x n`."""
    d = z.shape[1]
    i, j = np.triu_indices(d)
    features = np.concatenate([np.ones((z.shape[0], 1), dtype=z.dtype), z, z[:, i] * z[:, j]],
                              axis=1)
    return (features @ w["wq"][..., 0].T).T


def folded(weights: dict, dtype=np.float32) -> dict:
    """The weights of :func:`fast_forward`, in ``dtype``: with ``s_l = 1 / (1 +
    exp(-2 a_l))`` (so ``tanh(a_l) = 2 s_l - 1``) the layers read ``s`` instead of
    ``tanh``: ``-2 a_1 = z (-2 W_1) + (-2 b_1)``, ``-2 a_2 = s_1 (-4 W_2) + (-2 (b_2 -
    1^T W_2))`` and ``out = s_2 (2 W_3) + (b_3 - 1^T W_3)``."""
    w = {name: np.asarray(weights[name], dtype=np.float64) for name in PARAMETERS}

    def colsum(a):  # 1^T W per member: members x 1 x out
        return a.sum(axis=1, keepdims=True)

    out = {"w1": -2 * w["w1"], "b1": -2 * w["b1"],
           "w2": -4 * w["w2"], "b2": -2 * (w["b2"] - colsum(w["w2"])),
           "w3": 2 * w["w3"], "b3": w["b3"] - colsum(w["w3"]), "wq": w["wq"]}
    return {k: v.astype(dtype) for k, v in out.items()}


def fast_forward(fold: dict, z: np.ndarray) -> np.ndarray:
    """:func:`forward` with the weights :func:`folded` gives: `members x n x 2`."""
    z = np.asarray(z, dtype=fold["w1"].dtype)
    with np.errstate(over="ignore"):  # exp(-2 a) = inf: s = 0, tanh's -1
        s = _unit(np.matmul(z, fold["w1"]), fold["b1"])
        s = _unit(np.matmul(s, fold["w2"]), fold["b2"])
    out = np.matmul(s, fold["w3"])
    out += fold["b3"]
    out[..., 0] += _trend(fold, z)
    return out


def _unit(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``1 / (1 + exp(a + b))`` in place of ``a``."""
    a += b
    np.exp(a, out=a)
    a += 1
    return np.reciprocal(a, out=a)
