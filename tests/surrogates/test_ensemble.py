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
