"""A deep ensemble of small MLPs with a quadratic skip term, batched over members.

Each member maps standardised parameters ``z`` (`n x d`) to the onset Mach and a
censoring logit::

    onset  = y_mean + y_scale * (q(z) . w_q  +  mlp(z)[0])
    logit  = mlp(z)[1]

with ``q(z) = [1, z_i, z_i z_j]`` the full quadratic features and a tanh MLP of two
hidden layers: the quadratic term carries the smooth trend, the MLP the rest. All
members are evaluated together (leading member axis, `members x ...`).
"""

import math

import torch
from torch import nn


def quadratic_features(z: torch.Tensor) -> torch.Tensor:
    """``[1, z, z_i z_j (i <= j)]``: `n x (1 + d + d(d+1)/2)`."""
    n, d = z.shape
    i, j = torch.triu_indices(d, d)
    return torch.cat([torch.ones(n, 1, dtype=z.dtype), z, z[:, i] * z[:, j]], dim=1)


class Ensemble(nn.Module):
    """``members`` MLPs of width ``hidden``, inputs `n x d`; outputs `members x n x 2`;
    parameters of ``dtype`` (their initial values drawn in double precision)."""

    def __init__(self, d: int, members: int = 5, hidden: int = 32, *, seed: int = 0,
                 dtype: torch.dtype = torch.float64):
        super().__init__()
        g = torch.Generator().manual_seed(seed)
        n_quad = 1 + d + d * (d + 1) // 2

        def layer(fan_in: int, fan_out: int) -> tuple[nn.Parameter, nn.Parameter]:
            bound = 1 / math.sqrt(fan_in)
            w = (torch.rand(members, fan_in, fan_out, generator=g, dtype=torch.float64) * 2
                 - 1) * bound
            return nn.Parameter(w), nn.Parameter(torch.zeros(members, 1, fan_out,
                                                             dtype=torch.float64))

        self.w1, self.b1 = layer(d, hidden)
        self.w2, self.b2 = layer(hidden, hidden)
        self.w3, self.b3 = layer(hidden, 2)
        with torch.no_grad():
            self.w3.mul_(0.1)  # start near the quadratic trend
        self.wq = nn.Parameter(torch.zeros(members, n_quad, 1, dtype=torch.float64))
        self.to(dtype)  # drawn in double precision: the same start in either

    def forward(self, z: torch.Tensor, features: torch.Tensor | None = None) -> torch.Tensor:
        """Outputs for inputs ``z`` (`n x d`); ``features``: ``quadratic_features(z)``
        if already at hand (training evaluates the same rows many times)."""
        members = self.w1.shape[0]
        z = z.to(self.w1.dtype)
        h = torch.tanh(torch.baddbmm(self.b1, z.expand(members, *z.shape), self.w1))
        h = torch.tanh(torch.baddbmm(self.b2, h, self.w2))
        out = torch.baddbmm(self.b3, h, self.w3)  # members x n x 2
        features = quadratic_features(z) if features is None else features
        trend = (features @ self.wq[..., 0].T).T  # members x n
        return torch.stack([out[..., 0] + trend, out[..., 1]], dim=-1)

