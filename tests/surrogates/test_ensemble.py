"""The ensemble: PyTorch (training) and NumPy (inference) compute the same network."""

import numpy as np
import torch

from surrogates.ensemble import Ensemble, quadratic_features
from surrogates.inference import PARAMETERS, forward


def test_numpy_forward_is_the_torch_forward():
    net = Ensemble(4, members=3, hidden=8, seed=5)
    with torch.no_grad():  # a trend and output layer away from their starting values
        net.wq.normal_(generator=torch.Generator().manual_seed(1))
        net.w3.mul_(10)
    z = np.random.default_rng(2).standard_normal((50, 4))
    weights = {k: v.detach().numpy() for k, v in net.state_dict().items()}
    assert set(weights) == set(PARAMETERS)
    with torch.no_grad():
        want = net(torch.as_tensor(z)).numpy()
    # the same double-precision arithmetic in another order: round-off only
    np.testing.assert_allclose(forward(weights, z), want, rtol=1e-12, atol=1e-12)


def test_quadratic_features_and_member_independence():
    z = torch.tensor([[1.0, 2.0], [3.0, -1.0]], dtype=torch.float64)
    f = quadratic_features(z)
    assert f.tolist() == [[1, 1, 2, 1, 2, 4], [1, 3, -1, 9, -3, 1]]
    net = Ensemble(2, members=4, hidden=6, seed=0)
    out = net(z)
    assert out.shape == (4, 2, 2)
    assert not torch.allclose(out[0], out[1])  # members start from other weights


def test_the_folded_sigmoid_forward_is_the_tanh_forward():
    """Inference's ``tanh`` as ``2 sigmoid(2 a) - 1`` with the affine parts folded into
    the weights: the same network to round-off, in double precision (1e-12) and in the
    float32 a model predicts in (its round-off, 1e-5 of the outputs' scale), also where
    units saturate and ``exp`` overflows (inputs of 1e3)."""
    from surrogates.inference import fast_forward, folded

    net = Ensemble(4, members=3, hidden=8, seed=5)
    with torch.no_grad():
        net.wq.normal_(generator=torch.Generator().manual_seed(1))
        net.w3.mul_(10)
    weights = {k: v.detach().numpy() for k, v in net.state_dict().items()}
    z = np.random.default_rng(2).standard_normal((50, 4))
    z[:5] *= 1e3  # saturated units: exp(-2 a) overflows to inf, s = 0
    want = forward(weights, z)
    np.testing.assert_allclose(fast_forward(folded(weights, np.float64), z), want,
                               rtol=1e-12, atol=1e-12 * np.abs(want).max())
    single = fast_forward(folded(weights), z.astype(np.float32))
    assert single.dtype == np.float32 and np.all(np.isfinite(single))
    scale = np.abs(want[:, 5:]).max()
    np.testing.assert_allclose(single[:, 5:], want[:, 5:], rtol=0, atol=1e-5 * scale)
