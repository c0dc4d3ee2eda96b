"""The onset surrogate: training, metrics, saving and loading, fast inference.

A model directory holds ``weights.npz`` (the ensemble's arrays, loaded with
``numpy.load(allow_pickle=False)``: no pickled code can run) and ``metadata.json``
(input names and domain, target scaling, calibration, training settings and report,
the weights' SHA-256). A damaged or foreign directory is refused. Inference runs in
NumPy (float32, in chunks that stay in cache), so a query needs no PyTorch; training
uses PyTorch (:mod:`surrogates.ensemble`).
"""

import hashlib
import json
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from lvstab.errors import InputError, StorageError
from lvstab.storage import atomic_path, file_digest, write_json
from surrogates.domain import Domain
from surrogates.inference import PARAMETERS, forward
from uq.model import Z95

if TYPE_CHECKING:
    from uq.space import InputSpace

KIND = "lvstab-onset-surrogate"
FORMAT = 2  # 2: weights.npz (format 1: weights.pt, a PyTorch state dict)


@dataclass
class Settings:
    """Training settings. ``widths``: the hidden widths tried, the one with the lowest
    validation loss kept (``hidden`` then records it); empty: ``hidden`` alone.
    ``polish``: L-BFGS iterations after Adam (0: none)."""

    members: int = 5
    hidden: int = 32
    epochs: int = 4000
    learning_rate: float = 3e-3
    patience: int = 800
    seed: int = 0
    validation: float = 0.15
    test: float = 0.15
    baselines: bool = True  # fit the quadratic surface and the GP for comparison
    widths: tuple[int, ...] = (8, 16, 32)
    polish: int = 3000

    def as_dict(self) -> dict:
        d = dict(self.__dict__)
        d["widths"] = list(self.widths)
        return d


@dataclass(frozen=True)
class Metrics:
    """Errors of predictions against observed onsets: ``n`` runs, ``rmse``, ``mae``,
    ``r2``, ``max_error`` (Mach) and ``coverage95`` (share inside the 95 % interval)."""

    n: int
    rmse: float
    mae: float
    r2: float
    max_error: float
    coverage95: float

    def as_dict(self) -> dict:
        return asdict(self)


def metrics(y: np.ndarray, mean: np.ndarray, std: np.ndarray) -> Metrics:
    err = mean - y
    ss = float(np.sum((y - y.mean()) ** 2))
    return Metrics(int(y.size), float(np.sqrt(np.mean(err**2))), float(np.mean(np.abs(err))),
                   float(1 - np.sum(err**2) / ss) if ss > 0 else float("nan"),
                   float(np.max(np.abs(err))), float(np.mean(np.abs(err) <= Z95 * std)))


@dataclass(frozen=True)
class TrainingReport:
    """What training measured: the held-out ``test`` split's :class:`Metrics`, the
    quadratic surface's and the Gaussian process's RMSE on the same split (``nan`` when
    not fitted), the ``splits`` sizes, the test split's ``test_samples`` (campaign
    sample indices) and, when given, the metrics on a ``separate_test`` campaign."""

    test: Metrics
    rmse_quadratic: float
    rmse_gp: float
    splits: dict[str, int]
    test_samples: list[int]
    separate_test: Metrics | None = None

    def as_dict(self) -> dict:
        d = {"test": self.test.as_dict(), "rmse_quadratic": self.rmse_quadratic,
             "rmse_gp": self.rmse_gp, "splits": dict(self.splits),
             "test_samples": list(self.test_samples)}
        if self.separate_test is not None:
            d["separate_test"] = self.separate_test.as_dict()
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "TrainingReport":
        separate = d.get("separate_test")
        return cls(Metrics(**d["test"]), d["rmse_quadratic"], d["rmse_gp"], d["splits"],
                   d["test_samples"], Metrics(**separate) if separate else None)


@dataclass(frozen=True)
class Prediction:
    """Per row (`n` each): ``mean`` onset Mach, ``std`` (calibrated: ``mean +- 1.96 std``
    is the 95 % interval), ``p_censored``, ``out_of_domain``; ``filled``: the inputs a
    query left out, taken at their nominal values."""

    mean: np.ndarray
    std: np.ndarray
    p_censored: np.ndarray
    out_of_domain: np.ndarray
    filled: tuple[str, ...] = ()

    def columns(self) -> dict[str, np.ndarray]:
        return {"onset_mean": self.mean, "onset_std": self.std, "p_censored": self.p_censored,
                "out_of_domain": self.out_of_domain}

    def frame(self, index=None):
        """The columns as a ``pandas.DataFrame``."""
        import pandas as pd

        return pd.DataFrame(self.columns(), index=index)


@dataclass
class OnsetSurrogate:
    """A trained ensemble with its domain, target scaling and calibration
    (:class:`uq.model.Model`)."""

    domain: Domain
    weights: dict[str, np.ndarray]
    y_mean: float
    y_scale: float
    calibration: float  # multiplies the ensemble spread for a 95 % interval
    metadata: dict = field(default_factory=dict)

    @property
    def names(self) -> tuple[str, ...]:
        return self.domain.names

    # -- prediction -------------------------------------------------------------------
    def _raw(self, x: np.ndarray, chunk: int = 2048) -> tuple[np.ndarray, ...]:
        """Ensemble mean, spread and censoring probability: each `n`. Chunks of 2048
        rows keep the `members x chunk x hidden` intermediates in cache."""
        if not hasattr(self, "_float"):
            self._float = {k: np.asarray(v, dtype=np.float32) for k, v in self.weights.items()}
        z_all = self.domain.standardise(x).astype(np.float32)
        n = x.shape[0]
        mean, spread, p_censored = (np.empty(n, dtype=np.float32) for _ in range(3))
        for start in range(0, n, chunk):
            out = forward(self._float, z_all[start : start + chunk])  # members x n x 2
            onset = out[..., 0]
            avg = onset.mean(0)
            std = np.sqrt(np.square(onset - avg).sum(0) / (onset.shape[0] - 1))
            stop = start + out.shape[1]
            mean[start:stop] = self.y_mean + self.y_scale * avg
            spread[start:stop] = self.y_scale * std
            p_censored[start:stop] = (0.5 + 0.5 * np.tanh(out[..., 1] / 2)).mean(0)  # sigmoid
        return mean, spread, p_censored

    def predict(self, inputs: "np.ndarray | Mapping[str, object]", *,
                fill: bool = False) -> Prediction:
        """Predictions for ``inputs``: an array (`n x d`, columns in :attr:`names`
        order), or columns by name (a mapping or a DataFrame); with ``fill`` a left-out
        name takes its nominal value (the input space's mean)."""
        x, filled = self.domain.matrix(inputs, fill=fill)
        mean, spread, p_censored = self._raw(x)
        return Prediction(mean.astype(float), (self.calibration * spread).astype(float),
                          p_censored.astype(float), self.domain.outside(x), tuple(filled))

    # -- storage ----------------------------------------------------------------------
    def save(self, path: str | Path) -> Path:
        path = Path(path)
        path.mkdir(parents=True, exist_ok=True)
        with atomic_path(path / "weights.npz") as tmp:
            with open(tmp, "wb") as f:
                np.savez(f, **{k: np.asarray(v, dtype=np.float64) for k, v in
                               self.weights.items()})
        digest = file_digest(path / "weights.npz")
        w1 = self.weights["w1"]
        meta = {**self.metadata, "kind": KIND, "format": FORMAT, "domain": self.domain.as_dict(),
                "y_mean": self.y_mean, "y_scale": self.y_scale, "calibration": self.calibration,
                "members": int(w1.shape[0]), "hidden": int(w1.shape[2]),
                "weights_sha256": digest}
        meta = json.loads(json.dumps(meta, default=float))  # as the file will hold it
        meta["model_sha256"] = _model_digest(meta)
        write_json(path / "metadata.json", meta)
        return path

    @classmethod
    def load(cls, path: str | Path) -> "OnsetSurrogate":
        """A saved model, checked before anything is built from it: the metadata's
        types and its hash (which covers every number in it and the weights' hash),
        the weights' hash, their arrays and shapes against the metadata."""
        path = Path(path)
        try:
            meta_file = path / "metadata.json"
            if meta_file.stat().st_size > 1 << 20:
                raise ValueError("larger than 1 MiB")
            meta = json.loads(meta_file.read_text())
        except (OSError, ValueError) as exc:
            raise StorageError(f"{path}: not a surrogate model directory "
                               f"({type(exc).__name__})") from None
        if not isinstance(meta, dict) or meta.get("kind") != KIND or meta.get("format") != FORMAT:
            found = meta.get("format") if isinstance(meta, dict) else None
            hint = "; retrain it: lvstab surrogate train DIR" if found == 1 else ""
            raise StorageError(f"{path}: not an lvstab onset surrogate of format {FORMAT} "
                               f"(found format {found!r}){hint}")
        if meta.get("model_sha256") != _model_digest(meta):
            raise StorageError(f"{path}: metadata.json does not match its hash (edited or "
                               "damaged); retrain: lvstab surrogate train DIR")
        _check_metadata(path, meta)
        weights = path / "weights.npz"
        if not weights.is_file() or file_digest(weights) != meta.get("weights_sha256"):
            raise StorageError(f"{path}: weights.npz is missing or does not match its "
                               "metadata (damaged or replaced)")
        try:
            with np.load(weights, allow_pickle=False) as data:
                arrays = {k: data[k] for k in data.files}
        except (OSError, ValueError) as exc:
            raise StorageError(f"{path}: weights.npz is not a plain array archive "
                               f"({str(exc).splitlines()[0]})") from None
        if set(arrays) != set(PARAMETERS):
            raise StorageError(f"{path}: weights.npz holds {sorted(arrays)}, expected "
                               f"{list(PARAMETERS)}")
        m, h, d = meta["members"], meta["hidden"], len(meta["domain"]["names"])
        shapes = {"w1": (m, d, h), "b1": (m, 1, h), "w2": (m, h, h), "b2": (m, 1, h),
                  "w3": (m, h, 2), "b3": (m, 1, 2), "wq": (m, 1 + d + d * (d + 1) // 2, 1)}
        for name, shape in shapes.items():
            if arrays[name].shape != shape or not np.all(np.isfinite(arrays[name])):
                raise StorageError(f"{path}: weights.npz: {name} has shape "
                                   f"{arrays[name].shape}, expected {shape} (finite)")
        return cls(Domain.from_dict(meta["domain"]), arrays, meta["y_mean"], meta["y_scale"],
                   meta["calibration"], meta)


def _model_digest(meta: dict) -> str:
    """SHA-256 of the metadata (every key but this hash), canonical JSON: covers the
    domain, scaling and calibration that change the answer, and the weights' hash."""
    rest = {k: v for k, v in meta.items() if k != "model_sha256"}
    return hashlib.sha256(json.dumps(rest, sort_keys=True).encode()).hexdigest()


def _check_metadata(path: Path, meta: dict) -> None:
    """Types and ranges of the metadata a model is built from (one-line errors)."""
    def bad(what: str) -> StorageError:
        return StorageError(f"{path}: metadata.json: {what}")

    for key in ("members", "hidden"):
        if not isinstance(meta.get(key), int) or not 1 <= meta[key] <= 1024:
            raise bad(f"{key}: expected an integer in 1..1024")
    for key in ("y_mean", "y_scale", "calibration"):
        value = meta.get(key)
        if not isinstance(value, int | float) or not np.isfinite(value) or (
                key != "y_mean" and value <= 0):
            raise bad(f"{key}: expected a finite number" + (" > 0" if key != "y_mean" else ""))
    domain = meta.get("domain")
    if not isinstance(domain, dict) or not isinstance(domain.get("names"), list) or not (
            1 <= len(domain["names"]) <= 256):
        raise bad("domain: expected names and their mean, scale, low, high")
    d = len(domain["names"])
    for key in ("mean", "scale", "low", "high"):
        values = domain.get(key)
        if not isinstance(values, list) or len(values) != d or not all(
                isinstance(v, int | float) and np.isfinite(v) for v in values):
            raise bad(f"domain.{key}: expected {d} finite numbers")
    if not all(v > 0 for v in domain["scale"]):
        raise bad("domain.scale: expected numbers > 0")


# -- training -------------------------------------------------------------------------
def _loss(out, y, censored):
    """Squared error on observed onsets, one-sided below the censoring Mach for censored
    runs (the onset lies above it), plus cross-entropy of the censoring head."""
    import torch

    pred = out[..., 0]
    err = torch.where(censored, torch.relu(y - pred), pred - y)
    bce = torch.nn.functional.binary_cross_entropy_with_logits(
        out[..., 1], censored.to(out.dtype).expand_as(out[..., 1]))
    return (err**2).mean() + 1e-3 * bce


def fit_ensemble(z_train, y_train, c_train, z_val, y_val, c_val, settings: Settings
                 ) -> dict[str, np.ndarray]:
    """The ensemble of each width in ``settings.widths`` (or ``settings.hidden``), the
    one with the lowest validation loss kept: its weights as arrays."""
    widths = tuple(settings.widths) or (settings.hidden,)
    best = None
    for width in widths:
        one = replace(settings, hidden=width)
        weights, loss = _fit_width(z_train, y_train, c_train, z_val, y_val, c_val, one)
        if best is None or loss < best[1]:
            best = (weights, loss, width)
    settings.hidden = best[2]
    return best[0]


def _fit_width(z_train, y_train, c_train, z_val, y_val, c_val, settings: Settings
               ) -> tuple[dict[str, np.ndarray], float]:
    """Adam on full batches, the best state by validation loss kept (early stopping),
    then the L-BFGS polish; the weights as arrays and their validation loss.
    Deterministic for a seed: the initial weights come from the ensemble's own
    generator, no global seed is set."""
    import torch

    from surrogates.baselines import quadratic_design
    from surrogates.ensemble import Ensemble

    t = torch.as_tensor
    zt, yt, ct = t(z_train), t(y_train), t(c_train)
    zv, yv, cv = t(z_val), t(y_val), t(c_val)
    net = Ensemble(z_train.shape[1], settings.members, settings.hidden, seed=settings.seed)
    # start the trend at the least-squares quadratic of the observed onsets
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
    if settings.polish:
        best_state, best = _polish(net, best_state, (zt, yt, ct), (zv, yv, cv), best,
                                   settings)
    return {k: v.numpy() for k, v in best_state.items()}, best


def _polish(net, state: dict, train: tuple, val: tuple, best: float, settings: Settings
            ) -> tuple[dict, float]:
    """L-BFGS from Adam's best state on the full training batch (strong Wolfe line
    search), ``settings.polish`` iterations in rounds of 50; the state with the lowest
    validation loss is kept. All rounds run: on the wide campaign the validation loss
    plateaus for several rounds and falls again (stopping after three flat rounds left
    its RMSE 23 % higher, above the GP's)."""
    import torch

    net.load_state_dict(state)
    opt = torch.optim.LBFGS(net.parameters(), lr=1.0, max_iter=50, history_size=50,
                            line_search_fn="strong_wolfe", tolerance_grad=1e-12,
                            tolerance_change=1e-15)

    def closure():
        opt.zero_grad()
        loss = _loss(net(train[0]), train[1], train[2])
        loss.backward()
        return loss

    for _ in range(max(1, settings.polish // 50)):
        opt.step(closure)
        with torch.no_grad():
            val_loss = float(_loss(net(val[0]), val[1], val[2]))
        if not np.isfinite(val_loss):
            break
        if val_loss < best:
            best = val_loss
            state = {k: v.detach().clone() for k, v in net.state_dict().items()}
    return state, best


def training_data(results, names: list[str]) -> tuple[np.ndarray, ...]:
    ok = results[results["status"] == "ok"].sort_values("sample")
    if len(ok) < 20:
        raise InputError(f"surrogate: need at least 20 successful runs to train, got {len(ok)}")
    return (ok[names].to_numpy(float), ok["onset_mach"].to_numpy(float),
            ok["censored"].to_numpy(bool), ok["sample"].to_numpy())


def train(results, space: "InputSpace", settings: Settings | None = None, *,
          metadata: dict | None = None) -> tuple[OnsetSurrogate, TrainingReport]:
    """Fit the ensemble to a campaign's results (a DataFrame with the space's columns,
    ``onset_mach``, ``censored``, ``status``, ``sample``); report held-out test metrics
    and the two baselines fitted to the same training runs. ``metadata`` is stored with
    the model (the campaign's hash, ``M_req``, ...)."""
    settings = settings or Settings()
    domain = Domain.of_space(space)
    x, y, c, samples = training_data(results, list(domain.names))
    n = y.size
    order = np.random.default_rng(settings.seed).permutation(n)
    n_test, n_val = round(settings.test * n), round(settings.validation * n)
    test, val, fit = order[:n_test], order[n_test : n_test + n_val], order[n_test + n_val :]
    z = domain.standardise(x)
    observed = y[fit][~c[fit]]
    y_mean, y_scale = float(observed.mean()), float(observed.std() or 1.0)
    ys = (y - y_mean) / y_scale
    weights = fit_ensemble(z[fit], ys[fit], c[fit], z[val], ys[val], c[val], settings)
    model = OnsetSurrogate(domain, weights, y_mean, y_scale, 1.0)
    # calibrate the spread on the validation split (observed onsets)
    mean, spread, _ = model._raw(x[val])
    keep = ~c[val]
    ratio = np.abs(mean[keep] - y[val][keep]) / np.maximum(spread[keep], 1e-12)
    model.calibration = float(np.quantile(ratio, 0.95) / Z95) if keep.any() else 1.0
    tk = test[~c[test]]
    pred = model.predict(x[tk])
    rmse_quadratic = rmse_gp = float("nan")
    if settings.baselines:
        from surrogates.baselines import QuadraticSurface, gaussian_process

        known = np.concatenate([fit, val])
        known = known[~c[known]]
        quad = QuadraticSurface().fit(z[known], y[known])
        rmse_quadratic = float(np.sqrt(np.mean((quad.predict(z[tk]) - y[tk]) ** 2)))
        gp = gaussian_process(z[known], y[known], seed=settings.seed)
        rmse_gp = float(np.sqrt(np.mean((gp.predict(z[tk]) - y[tk]) ** 2)))
    report = TrainingReport(metrics(y[tk], pred.mean, pred.std), rmse_quadratic, rmse_gp,
                            {"train": int(fit.size), "validation": int(val.size),
                             "test": int(test.size)},
                            samples[tk].astype(int).tolist())
    model.metadata = {**(metadata or {}), "settings": settings.as_dict(),
                      "metrics": report.as_dict()}
    return model, report
