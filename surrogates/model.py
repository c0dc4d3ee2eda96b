"""The onset surrogate: its predictions, saving and loading, fast inference.

A model directory holds ``weights.npz`` (the ensemble's arrays, loaded with
``numpy.load(allow_pickle=False)``: no pickled code can run) and ``metadata.json``
(input names and domain, target scaling, calibration, training settings and report,
the weights' SHA-256). A damaged or foreign directory is refused. Inference runs in
NumPy (float32, in chunks that stay in cache), so a query needs no PyTorch; training
uses PyTorch (:mod:`surrogates.training`, :mod:`surrogates.ensemble`); the measures of
its accuracy are in :mod:`surrogates.metrics`.
"""

import hashlib
import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lvstab.errors import StorageError
from lvstab.jsonout import plain
from lvstab.storage import atomic_path, file_digest, write_json
from surrogates.domain import Domain
from surrogates.inference import PARAMETERS, fast_forward, folded

KIND = "lvstab-onset-surrogate"
FORMAT = 2  # 2: weights.npz (format 1: weights.pt, a PyTorch state dict)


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
    target: str = "onset_mach"  # what the model learned (``surrogate train --target``)

    def columns(self) -> dict[str, np.ndarray]:
        """``onset_mean, onset_std`` (another target: ``<target>_mean, <target>_std``),
        ``p_censored``, ``out_of_domain``."""
        name = "onset" if self.target == "onset_mach" else self.target
        return {f"{name}_mean": self.mean, f"{name}_std": self.std,
                "p_censored": self.p_censored, "out_of_domain": self.out_of_domain}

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
        rows keep the `members x chunk x hidden` intermediates in cache; float32, the
        hidden units as :func:`surrogates.inference.fast_forward` computes them."""
        if not hasattr(self, "_float"):
            self._float = folded(self.weights)
        n = x.shape[0]
        mean, spread, p_censored = (np.empty(n, dtype=np.float32) for _ in range(3))
        for start in range(0, n, chunk):  # standardised chunk by chunk: no n x d temporaries
            z = self.domain.standardise(x[start : start + chunk]).astype(np.float32)
            out = fast_forward(self._float, z)  # members x n x 2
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
                          p_censored.astype(float), self.domain.outside(x), tuple(filled),
                          self.metadata.get("target", "onset_mach"))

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
        dropped: list[str] = []
        meta = plain(meta, dropped)  # as the file will hold it (lvstab.storage.write_json)
        if dropped:  # the hash below must cover every number the model is read back with
            raise TypeError(f"metadata: no JSON form for {', '.join(dropped)}")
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
