"""Verified surrogate reliability and Sobol indices on models with known answers."""

import numpy as np
import pandas as pd
import pytest
import yaml
from scipy import stats

from fem.schema import validate
from uq.reliability import surrogate_failure_probability
from uq.sensitivity import sobol_indices
from workflows.config import CampaignConfig

CONFIG = validate(CampaignConfig, yaml.safe_load("""
parameters:
  stiffness_scale: {dist: normal, mean: 1.0, std: 0.05}
  normal_force_scale: {dist: normal, mean: 1.0, std: 0.10}
  chamber_pressure: {dist: normal, mean: 7.0e6, std: 2.45e5}
m_req: 0.9
"""))


def truth(frame: pd.DataFrame) -> np.ndarray:
    """onset = 1.05 + 1.2 (s - 1) - 0.3 (f - 1) - 0.1 (p - 7e6)/2.45e5: normal,
    mean 1.05, std sqrt(0.06^2 + 0.03^2 + 0.1^2)."""
    return (1.05 + 1.2 * (frame["stiffness_scale"] - 1) - 0.3 * (frame["normal_force_scale"] - 1)
            - 0.1 * (frame["chamber_pressure"] - 7e6) / 2.45e5).to_numpy()


SIGMA = np.sqrt(0.06**2 + 0.03**2 + 0.1**2)
P_TRUE = stats.norm.cdf(0.9, 1.05, SIGMA)


class Biased:
    """A surrogate with a systematic error of +bias, claiming a std of ``std``."""

    def __init__(self, bias: float, std: float):
        self.bias, self.std = bias, std

    def predict(self, frame):
        mean = truth(frame) + self.bias
        return pd.DataFrame({"onset_mean": mean, "onset_std": np.full(len(frame), self.std),
                             "p_censored": 0.0, "out_of_domain": False})


def test_verification_removes_the_surrogate_bias():
    """A surrogate 0.004 Mach too high underestimates P; the FE-verified band
    restores it. With every band sample verified the estimate is exact up to the
    binomial error of 1e6 samples (std ~2e-4 at P ~ 0.07)."""
    model = Biased(0.004, 0.003)
    r = surrogate_failure_probability(model, CONFIG, n=10**6, seed=4, verify=truth,
                                      max_verify=10**6)
    assert r["p_surrogate"] < P_TRUE - 5 * 2.6e-4  # the biased surrogate alone is off
    assert r["p_failure"] == pytest.approx(P_TRUE, abs=4 * 2.6e-4)
    assert r["p_failure_ci"][0] <= P_TRUE <= r["p_failure_ci"][1]


def test_subsampled_band_interval_covers_the_truth():
    """Verifying 200 of the band: the interval is wider but still covers."""
    model = Biased(0.004, 0.003)
    hits = 0
    for seed in range(20):
        r = surrogate_failure_probability(model, CONFIG, n=200_000, seed=seed, verify=truth,
                                          max_verify=200)
        hits += r["p_failure_ci"][0] <= P_TRUE <= r["p_failure_ci"][1]
    assert hits >= 18  # nominal >= 95 %; 20 trials: P(<= 17 hits) < 8 % at 95 %


class Linear:
    def predict(self, frame):
        return pd.DataFrame({"onset_mean": truth(frame), "onset_std": 0.0, "p_censored": 0.0,
                             "out_of_domain": False})


def test_sobol_indices_of_a_linear_model():
    """Additive model: S1 = ST = a_i^2 var_i / var."""
    s = sobol_indices(Linear(), CONFIG, n=4096)
    expected = {"stiffness_scale": 0.06**2, "normal_force_scale": 0.03**2,
                "chamber_pressure": 0.1**2}
    for name, v in expected.items():
        share = v / SIGMA**2
        assert s[name]["S1"] == pytest.approx(share, abs=max(3 * s[name]["S1_conf"], 0.01))
        assert s[name]["ST"] == pytest.approx(share, abs=max(3 * s[name]["ST_conf"], 0.01))
