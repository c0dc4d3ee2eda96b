"""Training the onset surrogate: every width and member in the same steps.

One :class:`surrogates.ensemble.Ensemble` per hidden width of ``Settings.widths``
(``members`` networks each), all trained by one optimiser on the sum of the members'
own losses, so each member's gradient is its own: Adam on the sum trains each as it
would be trained alone, and each keeps the state of its own lowest validation loss
(early stopping per member). The width whose members' mean validation loss is then
lowest is kept, and only it is polished by L-BFGS from those states, again keeping
each member's best; the polish stops when no member has improved for
``polish_patience`` iterations, and at a plateau (a round without any improvement) it
drops its curvature history and starts afresh, which is what gets the wide campaign
past its plateaus. Single precision by default, as inference runs. Deterministic for a
seed: the initial weights come from the ensemble's own generator, no global seed is
set.
"""

import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from lvstab.errors import InputError
from lvstab.threads import one_thread
from surrogates.domain import Domain
from surrogates.metrics import TrainingReport, metrics
from surrogates.model import OnsetSurrogate
from uq.model import Z95

if TYPE_CHECKING:
    from uq.space import InputSpace


@dataclass
class Settings:
    """Training settings. ``widths``: the hidden widths tried, the one with the lowest
    validation loss kept (``hidden`` then records it); empty: ``hidden`` alone.
    ``epochs``: Adam's at most (its cosine schedule's length), stopped when no member's
    validation loss has fallen for ``patience`` epochs; ``polish``: L-BFGS iterations at
    most (0: none), stopped after ``polish_patience`` without a member improving.
    Shorter schedules cost accuracy (docs/performance.md): 300 epochs train the default
    campaign in 18.6 s instead of 27.0 s (one benchmark run each), but leave the wide
    campaign above the GP."""

    members: int = 5
    hidden: int = 32
    epochs: int = 1000
    learning_rate: float = 3e-3
    patience: int = 200
    seed: int = 0
    validation: float = 0.15
    test: float = 0.15
    baselines: bool = True  # fit the quadratic surface and the GP for comparison
    widths: tuple[int, ...] = (8, 16, 32)
    polish: int = 3000
    polish_patience: int = 500
    precision: str = "float32"  # of the training arithmetic, as inference runs

    def as_dict(self) -> dict:
        d = dict(self.__dict__)
        d["widths"] = list(self.widths)
        return d


POLISH_ROUND = 50
"""L-BFGS iterations between two looks at the validation loss."""


def _loss(out, y, censored):
    """Each member's loss (`members`): squared error on observed onsets, one-sided below
    the censoring Mach for censored runs (the onset lies above it), plus cross-entropy
    of the censoring head."""
    import torch

    pred = out[..., 0]
    err = torch.where(censored, torch.relu(y - pred), pred - y)
    bce = torch.nn.functional.binary_cross_entropy_with_logits(
        out[..., 1], censored.to(out.dtype).expand_as(out[..., 1]), reduction="none")
    return (err**2).mean(dim=1) + 1e-3 * bce.mean(dim=1)


class _Group:
    """The ensembles of every width, trained in the same steps: one ``Ensemble`` per
    width (members of one width share its tensors); their members' losses side by side
    (`widths x members`), each member's lowest validation loss so far and its state."""

    def __init__(self, nets: list) -> None:
        import torch

        self.nets = nets
        self.best = torch.full((len(nets), nets[0].w1.shape[0]), float("inf"),
                               dtype=torch.float64)
        self.state = [{k: v.detach().clone() for k, v in n.named_parameters()} for n in nets]

    def parameters(self) -> list:
        return [p for n in self.nets for p in n.parameters()]

    def losses(self, data: tuple):
        """Each member's loss on ``data`` (`widths x members`)."""
        import torch

        return torch.stack([_loss(n(data[0], data[3]), data[1], data[2]) for n in self.nets])

    def keep_better(self, loss) -> bool:
        """Keep the members whose validation ``loss`` is lower; whether any was."""
        import torch

        loss = loss.detach().to(torch.float64)
        better = torch.isfinite(loss) & (loss < self.best)
        if not bool(better.any()):
            return False
        self.best = torch.where(better, loss, self.best)
        for net, state, mine in zip(self.nets, self.state, better, strict=True):
            if bool(mine.any()):
                for k, v in net.named_parameters():
                    pick = mine.view(-1, *([1] * (v.dim() - 1)))
                    state[k] = torch.where(pick, v.detach(), state[k])
        return True

    def only(self, index: int) -> "_Group":
        """The width ``index`` alone, with its members' best losses and states."""
        one = _Group([self.nets[index]])
        one.best, one.state = self.best[index : index + 1].clone(), [self.state[index]]
        return one

    def restore(self) -> None:
        """Every member back at its best state."""
        for net, state in zip(self.nets, self.state, strict=True):
            net.load_state_dict(state)


def fit_ensemble(z_train, y_train, c_train, z_val, y_val, c_val, settings: Settings
                 ) -> tuple[dict[str, np.ndarray], dict[int, float]]:
    """Every width of ``settings.widths`` (or ``settings.hidden``) trained at once; the
    weights of the width whose members' mean validation loss after Adam is lowest
    (``settings.hidden`` records it; it alone is polished) and each width's mean
    validation loss after Adam, on which the choice was made."""
    import torch

    from surrogates.baselines import quadratic_design
    from surrogates.ensemble import Ensemble, quadratic_features

    widths = tuple(settings.widths) or (settings.hidden,)
    dtype = getattr(torch, settings.precision)

    def t(a):
        return torch.as_tensor(a) if a.dtype == bool else torch.as_tensor(a, dtype=dtype)

    def data(z, y, c) -> tuple:  # inputs, targets, censoring, the inputs' quadratic features
        return t(z), t(y), t(c), quadratic_features(t(z))

    train, val = data(z_train, y_train, c_train), data(z_val, y_val, c_val)
    nets = [Ensemble(z_train.shape[1], settings.members, w, seed=settings.seed, dtype=dtype)
            for w in widths]
    # start the trend at the least-squares quadratic of the observed onsets
    keep = ~c_train
    coef, *_ = np.linalg.lstsq(quadratic_design(z_train[keep]), y_train[keep], rcond=None)
    with torch.no_grad():
        for net in nets:
            net.wq.copy_(torch.as_tensor(coef, dtype=dtype)[None, :, None].expand_as(net.wq))
    group = _Group(nets)
    _adam(group, train, val, settings)
    losses = dict(zip(widths, group.best.mean(dim=1).tolist(), strict=True))
    chosen = min(widths, key=losses.get)
    settings.hidden = chosen
    group = group.only(widths.index(chosen))
    if settings.polish:
        _polish(group, train, val, settings)
    group.restore()
    net = group.nets[0]
    return {k: v.detach().to(torch.float64).numpy() for k, v in net.state_dict().items()}, \
        losses


def _adam(group: _Group, train: tuple, val: tuple, settings: Settings) -> None:
    """Adam on full batches with a cosine schedule; each member's best state kept,
    stopped when none has improved for ``settings.patience`` epochs."""
    import torch

    opt = torch.optim.Adam(group.parameters(), lr=settings.learning_rate)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, settings.epochs)
    since = 0
    for _ in range(settings.epochs):
        opt.zero_grad()
        group.losses(train).sum().backward()
        opt.step()
        sched.step()
        with torch.no_grad():
            improved = group.keep_better(group.losses(val))
        since = 0 if improved else since + 1
        if since > settings.patience:
            break


def _polish(group: _Group, train: tuple, val: tuple, settings: Settings) -> None:
    """L-BFGS (strong Wolfe line search) on the full training batch from each member's
    best state, in rounds of :data:`POLISH_ROUND` iterations; each member's best kept.
    A round in which no member improves drops the curvature history (a fresh start from
    the current point); ``settings.polish_patience`` iterations without improvement, or
    ``settings.polish`` in all, end it."""
    import torch

    group.restore()

    def optimiser():
        return torch.optim.LBFGS(group.parameters(), lr=1.0, max_iter=POLISH_ROUND,
                                 history_size=50, line_search_fn="strong_wolfe",
                                 tolerance_grad=1e-12, tolerance_change=1e-15)

    def closure():
        opt.zero_grad()
        loss = group.losses(train).sum()
        loss.backward()
        return loss

    opt, since = optimiser(), 0
    for _ in range(max(1, settings.polish // POLISH_ROUND)):
        opt.step(closure)
        with torch.no_grad():
            val_loss = group.losses(val)
        if not bool(torch.isfinite(val_loss).all()):
            break
        if group.keep_better(val_loss):
            since = 0
        else:
            since += POLISH_ROUND
            if since >= settings.polish_patience:
                break
            opt = optimiser()


TARGET = "onset_mach"  # the default output; censored runs bound it from below
MIN_OBSERVED = 5  # runs with a value in range: the target's scale and a validation split


def training_data(results, names: list[str], target: str = TARGET) -> tuple[np.ndarray, ...]:
    """Inputs, target, censoring and sample ids of the successful runs. Any recorded
    numeric output may be the target; only the onset is censored (a margin is not),
    and runs without a finite value of it (a margin with no crossover) are left out."""
    if target not in results.columns:
        import pandas as pd

        numeric = [c for c in results.columns if c not in names and c != "sample"
                   and pd.api.types.is_numeric_dtype(results[c])]
        raise InputError(f"--target: no column {target!r} in the results; numeric outputs: "
                         f"{', '.join(numeric)}")
    ok = results[results["status"] == "ok"].sort_values("sample")
    y = ok[target].to_numpy(float)
    censored = ok["censored"].to_numpy(bool) if target == TARGET else np.zeros(y.size, bool)
    keep = np.isfinite(y) | censored
    if keep.sum() < 20:
        raise InputError(f"surrogate: need at least 20 successful runs with a finite "
                         f"{target} to train, got {int(keep.sum())}")
    if (~censored[keep]).sum() < MIN_OBSERVED:
        raise InputError(f"surrogate: only {int((~censored[keep]).sum())} of {int(keep.sum())} "
                         f"runs have an onset in range (the others are censored): too few "
                         f"to learn it; a controlled vehicle's margins can be learned "
                         f"instead (--target, docs/control.md)")
    ok, y, censored = ok[keep], y[keep], censored[keep]
    return ok[names].to_numpy(float), y, censored, ok["sample"].to_numpy()


def train(results, space: "InputSpace", settings: Settings | None = None, *,
          metadata: dict | None = None, target: str = TARGET
          ) -> tuple[OnsetSurrogate, TrainingReport]:
    """Fit the ensemble to a campaign's results (a DataFrame with the space's columns,
    ``target`` (default ``onset_mach``), ``censored``, ``status``, ``sample``); report
    held-out test metrics, the two baselines fitted to the same training runs, and the
    seconds each took. ``metadata`` is stored with the model (the campaign's hash,
    ``M_req``, ...; the target's name too). On one thread (:func:`lvstab.threads.one_thread`)."""
    with one_thread():
        return _train(results, space, settings or Settings(), metadata, target)


def _train(results, space: "InputSpace", settings: Settings, metadata: dict | None,
           target: str) -> tuple[OnsetSurrogate, TrainingReport]:
    domain = Domain.of_space(space)
    x, y, c, samples = training_data(results, list(domain.names), target)
    n = y.size
    order = np.random.default_rng(settings.seed).permutation(n)
    n_test, n_val = round(settings.test * n), round(settings.validation * n)
    test, val, fit = order[:n_test], order[n_test : n_test + n_val], order[n_test + n_val :]
    z = domain.standardise(x)
    observed = y[fit][~c[fit]]
    y_mean, y_scale = float(observed.mean()), float(observed.std() or 1.0)
    ys = (y - y_mean) / y_scale
    start = time.perf_counter()
    weights, _ = fit_ensemble(z[fit], ys[fit], c[fit], z[val], ys[val], c[val], settings)
    train_seconds = time.perf_counter() - start
    model = OnsetSurrogate(domain, weights, y_mean, y_scale, 1.0)
    # calibrate the spread on the validation split (observed onsets)
    mean, spread, _ = model._raw(x[val])
    keep = ~c[val]
    ratio = np.abs(mean[keep] - y[val][keep]) / np.maximum(spread[keep], 1e-12)
    model.calibration = float(np.quantile(ratio, 0.95) / Z95) if keep.any() else 1.0
    tk = test[~c[test]]
    pred = model.predict(x[tk])
    rmse_quadratic = rmse_gp = baseline_seconds = float("nan")
    if settings.baselines:
        from surrogates.baselines import QuadraticSurface, gaussian_process

        start = time.perf_counter()
        known = np.concatenate([fit, val])
        known = known[~c[known]]
        quad = QuadraticSurface().fit(z[known], y[known])
        rmse_quadratic = float(np.sqrt(np.mean((quad.predict(z[tk]) - y[tk]) ** 2)))
        gp = gaussian_process(z[known], y[known], seed=settings.seed)
        rmse_gp = float(np.sqrt(np.mean((gp.predict(z[tk]) - y[tk]) ** 2)))
        baseline_seconds = time.perf_counter() - start
    report = TrainingReport(metrics(y[tk], pred.mean, pred.std), rmse_quadratic, rmse_gp,
                            {"train": int(fit.size), "validation": int(val.size),
                             "test": int(test.size)},
                            samples[tk].astype(int).tolist(), train_seconds=train_seconds,
                            baseline_seconds=baseline_seconds)
    model.metadata = {**(metadata or {}), "target": target, "settings": settings.as_dict(),
                      "metrics": report.as_dict(timing=False)}
    return model, report
