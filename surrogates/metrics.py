"""What a surrogate's predictions are measured by: errors against observed onsets and
the training report (held-out split, baselines, splits)."""

from dataclasses import asdict, dataclass

import numpy as np

from uq.model import Z95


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
    sample indices), the wall ``seconds`` of the ensemble's fit and of the baselines'
    (``train_seconds``, ``baseline_seconds``) and, when given, the metrics on a
    ``separate_test`` campaign."""

    test: Metrics
    rmse_quadratic: float
    rmse_gp: float
    splits: dict[str, int]
    test_samples: list[int]
    separate_test: Metrics | None = None
    train_seconds: float = float("nan")
    baseline_seconds: float = float("nan")

    def as_dict(self, *, timing: bool = True) -> dict:
        """The report as a JSON-ready mapping; ``timing=False`` leaves the seconds out
        (a model's metadata: the same campaign and seed give the same files)."""
        d = {"test": self.test.as_dict(), "rmse_quadratic": self.rmse_quadratic,
             "rmse_gp": self.rmse_gp, "splits": dict(self.splits),
             "test_samples": list(self.test_samples)}
        if timing:
            d |= {"train_seconds": self.train_seconds, "baseline_seconds": self.baseline_seconds}
        if self.separate_test is not None:
            d["separate_test"] = self.separate_test.as_dict()
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "TrainingReport":
        separate = d.get("separate_test")
        return cls(Metrics(**d["test"]), d["rmse_quadratic"], d["rmse_gp"], d["splits"],
                   d["test_samples"], Metrics(**separate) if separate else None,
                   d.get("train_seconds", float("nan")), d.get("baseline_seconds", float("nan")))
