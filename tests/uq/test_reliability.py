"""Verified surrogate reliability and Sobol indices on models with known answers."""


import numpy as np
import pytest
from scipy import stats

from uq.distributions import Normal
from uq.model import Predicted
from uq.reliability import surrogate_failure_probability
from uq.sensitivity import sobol_indices
from uq.space import InputSpace

NAMES = ("stiffness_scale", "normal_force_scale", "chamber_pressure")
SPACE = InputSpace(NAMES, (Normal(dist="normal", mean=1.0, std=0.05),
                           Normal(dist="normal", mean=1.0, std=0.10),
                           Normal(dist="normal", mean=7.0e6, std=2.45e5)))
M_REQ = 0.9


def truth(x: np.ndarray) -> np.ndarray:
    """onset = 1.05 + 1.2 (s - 1) - 0.3 (f - 1) - 0.1 (p - 7e6)/2.45e5: normal,
    mean 1.05, std sqrt(0.06^2 + 0.03^2 + 0.1^2)."""
    return 1.05 + 1.2 * (x[:, 0] - 1) - 0.3 * (x[:, 1] - 1) - 0.1 * (x[:, 2] - 7e6) / 2.45e5


SIGMA = np.sqrt(0.06**2 + 0.03**2 + 0.1**2)  # 0.1204
P_TRUE = stats.norm.cdf(0.9, 1.05, SIGMA)  # 0.1064


def binomial_se(p: float, n: int) -> float:
    """Standard error of a Monte Carlo fraction of ``n`` samples."""
    return float(np.sqrt(p * (1 - p) / n))


class Biased:
    """A surrogate with a systematic error of +bias, claiming a std of ``std``."""

    names = NAMES

    def __init__(self, bias: float, std: float):
        self.bias, self.std = bias, std

    def predict(self, x):
        return Predicted(truth(x) + self.bias, np.full(len(x), self.std))


def test_verification_removes_the_surrogate_bias():
    """A surrogate 0.004 Mach too high underestimates P; the FE-verified band
    restores it. With every band sample verified the estimate is exact up to the
    binomial error of 1e6 samples: P = 0.1064, standard error 3.1e-4."""
    model = Biased(0.004, 0.003)
    se = binomial_se(P_TRUE, 10**6)
    r = surrogate_failure_probability(model, SPACE, M_REQ, n=10**6, seed=4, verify=truth,
                                      max_verify=10**6)
    # the bias shifts P by about phi(1.246) 0.004 / 0.1204 = 0.0061, twenty standard errors
    assert r.p_surrogate < P_TRUE - 5 * se  # the biased surrogate alone is off
    assert r.p_failure == pytest.approx(P_TRUE, abs=4 * se)  # 4 sigma: 6e-5 false alarms
    assert r.p_failure_ci[0] <= P_TRUE <= r.p_failure_ci[1]


def test_subsampled_band_interval_covers_the_truth():
    """Verifying 200 of the band: the interval is wider but still covers."""
    model = Biased(0.004, 0.003)
    hits = 0
    for seed in range(20):
        r = surrogate_failure_probability(model, SPACE, M_REQ, n=200_000, seed=seed,
                                          verify=truth, max_verify=200)
        hits += r.p_failure_ci[0] <= P_TRUE <= r.p_failure_ci[1]
    assert hits >= 18  # nominal >= 95 %; 20 trials: P(<= 17 hits) < 8 % at 95 %


class Linear:
    names = NAMES

    def predict(self, x):
        return Predicted(truth(x), np.zeros(len(x)))


def test_sobol_indices_of_a_linear_model():
    """Additive model: S1 = ST = a_i^2 var_i / var."""
    s = sobol_indices(Linear(), SPACE, n=4096).as_dict()
    expected = {"stiffness_scale": 0.06**2, "normal_force_scale": 0.03**2,
                "chamber_pressure": 0.1**2}
    for name, v in expected.items():
        share = v / SIGMA**2
        # S1_conf, ST_conf: SALib's 95 % bootstrap half-widths (1.96 sigma), so 3 of them
        # are about 6 sigma; the floor 0.01 covers the Saltelli estimators' bias at n = 4096
        assert s[name]["S1"] == pytest.approx(share, abs=max(3 * s[name]["S1_conf"], 0.01))
        assert s[name]["ST"] == pytest.approx(share, abs=max(3 * s[name]["ST_conf"], 0.01))
