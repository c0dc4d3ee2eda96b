"""The onset surrogate: training from a campaign, metrics, saving and loading.

A model directory holds ``weights.pt`` (a plain state dict, loaded with
``torch.load(weights_only=True)``: no pickled code runs) and ``metadata.json``
(parameter names and domain, target scaling, calibration, the campaign's hash,
training settings, test metrics, the weights' SHA-256). A damaged or foreign
directory is refused.
"""

import hashlib
import json
import pickle
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from lvstab.errors import InputError, StorageError
from lvstab.storage import atomic_path, write_json
from surrogates.domain import Domain
from surrogates.ensemble import Ensemble

KIND = "lvstab-onset-surrogate"
FORMAT = 1
Z95 = 1.959963984540054


@dataclass
class Settings:
    members: int = 5
    hidden: int = 32
    epochs: int = 4000
    learning_rate: float = 3e-3
    patience: int = 800
    seed: int = 0
    validation: float = 0.15
    test: float = 0.15
    baselines: bool = True  # fit the quadratic surface and the GP for comparison

    def as_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass
class OnsetSurrogate:
    """A trained ensemble with its domain, target scaling and calibration."""

    domain: Domain
    net: Ensemble
    y_mean: float
    y_scale: float
    calibration: float  # multiplies the ensemble spread for a 95 % interval
    metadata: dict = field(default_factory=dict)

    # -- prediction -------------------------------------------------------------------
    def _raw(self, x: np.ndarray, chunk: int = 2048) -> tuple[np.ndarray, ...]:
        """Ensemble mean, spread and censoring probability: each `n`. Chunks of 2048
        rows keep the `members x chunk x hidden` intermediates in cache (10^6 rows at
        once are memory-bound and 2.5x slower)."""
        net = self._fast()
        z_all = torch.as_tensor(self.domain.standardise(x), dtype=torch.float32)
        mean, spread, p_censored = (np.empty(x.shape[0], dtype=np.float32) for _ in range(3))
        with torch.no_grad():
            for start in range(0, x.shape[0], chunk):
                out = net(z_all[start : start + chunk])  # members x n x 2
                onset = out[..., 0]
                avg = onset.mean(0)  # by hand: torch.std_mean over 5 members is 10x slower
                std = ((onset - avg).square().sum(0) / (onset.shape[0] - 1)).sqrt()
                stop = start + out.shape[1]
                mean[start:stop] = (self.y_mean + self.y_scale * avg).numpy()
                spread[start:stop] = (self.y_scale * std).numpy()
                p_censored[start:stop] = torch.sigmoid(out[..., 1]).mean(0).numpy()
        return mean, spread, p_censored

    def _fast(self) -> Ensemble:
        if not hasattr(self, "_float"):
            self._float = Ensemble(len(self.domain.names), self.net.w1.shape[0],
                                   self.net.w1.shape[2])
            self._float.load_state_dict(self.net.state_dict())
            self._float = self._float.float().eval()
        return self._float

    def predict(self, frame: pd.DataFrame) -> pd.DataFrame:
        """Per row: ``onset_mean``, ``onset_std`` (calibrated, so that mean +- 1.96 std
        is the 95 % interval), ``p_censored``, ``out_of_domain``."""
        x = self.domain.matrix(frame)
        mean, spread, p_censored = self._raw(x)
        return pd.DataFrame({"onset_mean": mean.astype(float),
                             "onset_std": (self.calibration * spread).astype(float),
                             "p_censored": p_censored.astype(float),
                             "out_of_domain": self.domain.outside(x)}, index=frame.index)

    # -- storage ----------------------------------------------------------------------
    def save(self, path: str | Path) -> Path:
        path = Path(path)
        path.mkdir(parents=True, exist_ok=True)
        with atomic_path(path / "weights.pt") as tmp:
            torch.save({k: v.detach().clone() for k, v in self.net.state_dict().items()}, tmp)
        digest = hashlib.sha256((path / "weights.pt").read_bytes()).hexdigest()
        meta = {**self.metadata, "kind": KIND, "format": FORMAT, "domain": self.domain.as_dict(),
                "y_mean": self.y_mean, "y_scale": self.y_scale, "calibration": self.calibration,
                "members": int(self.net.w1.shape[0]), "hidden": int(self.net.w1.shape[2]),
                "weights_sha256": digest}
        write_json(path / "metadata.json", meta)
        return path

    @classmethod
    def load(cls, path: str | Path) -> "OnsetSurrogate":
        path = Path(path)
        try:
            meta = json.loads((path / "metadata.json").read_text())
        except (OSError, ValueError) as exc:
            raise StorageError(f"{path}: not a surrogate model directory "
                               f"({type(exc).__name__})") from None
        if meta.get("kind") != KIND or meta.get("format") != FORMAT:
            raise StorageError(f"{path}: not an lvstab onset surrogate (kind "
                               f"{meta.get('kind')!r}, format {meta.get('format')!r})")
        weights = path / "weights.pt"
        if not weights.is_file() or hashlib.sha256(weights.read_bytes()).hexdigest() \
                != meta.get("weights_sha256"):
            raise StorageError(f"{path}: weights.pt is missing or does not match its "
                               "metadata (damaged or replaced)")
        domain = Domain.from_dict(meta["domain"])
        net = Ensemble(len(domain.names), meta["members"], meta["hidden"])
        try:
            state = torch.load(weights, weights_only=True)  # tensors only: no code runs
        except pickle.UnpicklingError:
            raise StorageError(f"{path}: weights.pt holds objects other than tensors; "
                               "refused") from None
        try:
            net.load_state_dict(state)
        except (RuntimeError, ValueError, TypeError) as exc:
            raise StorageError(f"{path}: weights.pt does not fit the model "
                               f"({str(exc).splitlines()[0]})") from None
        return cls(domain, net, meta["y_mean"], meta["y_scale"], meta["calibration"], meta)


# -- training -------------------------------------------------------------------------
def _loss(out: torch.Tensor, y: torch.Tensor, censored: torch.Tensor) -> torch.Tensor:
    """Squared error on observed onsets, one-sided below the censoring Mach for censored
    runs (the onset lies above it), plus cross-entropy of the censoring head."""
    pred = out[..., 0]
    err = torch.where(censored, torch.relu(y - pred), pred - y)
    bce = torch.nn.functional.binary_cross_entropy_with_logits(
        out[..., 1], censored.to(out.dtype).expand_as(out[..., 1]))
    return (err**2).mean() + 1e-3 * bce


def fit_ensemble(z_train, y_train, c_train, z_val, y_val, c_val, settings: Settings):
    """Adam on full batches, the best state by validation loss kept (early stopping)."""
    torch.manual_seed(settings.seed)
    t = lambda a: torch.as_tensor(a)  # noqa: E731
    zt, yt, ct = t(z_train), t(y_train), t(c_train)
    zv, yv, cv = t(z_val), t(y_val), t(c_val)
    net = Ensemble(z_train.shape[1], settings.members, settings.hidden, seed=settings.seed)
    # start the trend at the least-squares quadratic of the observed onsets
    from surrogates.baselines import quadratic_design
    keep = ~c_train
    coef, *_ = np.linalg.lstsq(quadratic_design(z_train[keep]), y_train[keep], rcond=None)
    with torch.no_grad():
        net.wq.copy_(torch.as_tensor(coef)[None, :, None].expand_as(net.wq))
    opt = torch.optim.Adam(net.parameters(), lr=settings.learning_rate)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, settings.epochs)
    best, best_state, since = np.inf, None, 0
    for _ in range(settings.epochs):
        opt.zero_grad()
        loss = _loss(net(zt), yt, ct)
        loss.backward()
        opt.step()
        sched.step()
        with torch.no_grad():
            val = float(_loss(net(zv), yv, cv))
        if val < best:
            best, since = val, 0
            best_state = {k: v.detach().clone() for k, v in net.state_dict().items()}
        else:
            since += 1
            if since > settings.patience:
                break
    net.load_state_dict(best_state)
    return net


def metrics(y: np.ndarray, mean: np.ndarray, std: np.ndarray) -> dict:
    err = mean - y
    ss = float(np.sum((y - y.mean()) ** 2))
    return {"n": int(y.size), "rmse": float(np.sqrt(np.mean(err**2))),
            "mae": float(np.mean(np.abs(err))),
            "r2": float(1 - np.sum(err**2) / ss) if ss > 0 else float("nan"),
            "max_error": float(np.max(np.abs(err))),
            "coverage95": float(np.mean(np.abs(err) <= Z95 * std))}


def training_data(results: pd.DataFrame, names: list[str]):
    ok = results[results["status"] == "ok"].sort_values("sample")
    if len(ok) < 20:
        raise InputError(f"surrogate: need at least 20 successful runs to train, got {len(ok)}")
    return (ok[names].to_numpy(float), ok["onset_mach"].to_numpy(float),
            ok["censored"].to_numpy(bool))


def train(results: pd.DataFrame, config, settings: Settings | None = None, *,
          campaign_hash: str = "") -> tuple[OnsetSurrogate, dict]:
    """Fit the ensemble to a campaign's results; report held-out test metrics and the
    two baselines fitted to the same training runs."""
    from surrogates.baselines import QuadraticSurface, gaussian_process

    settings = settings or Settings()
    domain = Domain.of_campaign(config)
    x, y, c = training_data(results, list(domain.names))
    n = y.size
    order = np.random.default_rng(settings.seed).permutation(n)
    n_test, n_val = round(settings.test * n), round(settings.validation * n)
    test, val, fit = order[:n_test], order[n_test : n_test + n_val], order[n_test + n_val :]
    z = domain.standardise(x)
    observed = y[fit][~c[fit]]
    y_mean, y_scale = float(observed.mean()), float(observed.std() or 1.0)
    ys = (y - y_mean) / y_scale
    net = fit_ensemble(z[fit], ys[fit], c[fit], z[val], ys[val], c[val], settings)
    model = OnsetSurrogate(domain, net, y_mean, y_scale, 1.0)
    # calibrate the spread on the validation split (observed onsets)
    mean, spread, _ = model._raw(x[val])
    keep = ~c[val]
    ratio = np.abs(mean[keep] - y[val][keep]) / np.maximum(spread[keep], 1e-12)
    model.calibration = float(np.quantile(ratio, 0.95) / Z95) if keep.any() else 1.0
    report = {}
    tk = test[~c[test]]
    pred = model.predict(pd.DataFrame(x[tk], columns=domain.names))
    report["test"] = metrics(y[tk], pred["onset_mean"].to_numpy(), pred["onset_std"].to_numpy())
    known = np.concatenate([fit, val])
    known = known[~c[known]]
    report["rmse_quadratic"] = report["rmse_gp"] = float("nan")
    if settings.baselines:
        quad = QuadraticSurface().fit(z[known], y[known])
        report["rmse_quadratic"] = float(np.sqrt(np.mean((quad.predict(z[tk]) - y[tk]) ** 2)))
        gp = gaussian_process(z[known], y[known], seed=settings.seed)
        report["rmse_gp"] = float(np.sqrt(np.mean((gp.predict(z[tk]) - y[tk]) ** 2)))
    report["splits"] = {"train": int(fit.size), "validation": int(val.size),
                        "test": int(test.size)}
    samples = results[results["status"] == "ok"].sort_values("sample")["sample"].to_numpy()
    report["test_samples"] = samples[tk].astype(int).tolist()  # for parity plots
    model.metadata = {"campaign_hash": campaign_hash, "m_req": float(config.m_req),
                      "settings": settings.as_dict(), "metrics": report,
                      "mach": config.mach.model_dump()}
    return model, report
