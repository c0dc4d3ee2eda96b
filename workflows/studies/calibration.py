"""Learning a campaign's stiffness from a modal test (docs/calibration.md).

The prior is the campaign's own for its stiffness inputs (:func:`stiffness_inputs`:
``stiffness_scale``, segment ``E_over_rho`` paths, the stiffness field's
Karhunen-Loeve coefficients); the other inputs keep their prior. The likelihood of
a test (:class:`Likelihood`) is that of its measured frequencies (normal errors of
``std_hz``, or lognormal ones of log-std ``std_hz / f``) and, when given, of its
shapes (the model's shape scaled to the measured one by least squares, residuals
normal with ``std`` times the mode's largest measured deflection); model modes are
paired with measured ones by number (the ``k``-th mode above the rigid-body modes),
and the modal assurance criterion of that pairing is reported (:func:`pairing`).
The test article is the campaign's vehicle at the test's propellant load and
boundary (:mod:`fem.flight.modal_survey`), evaluated at the other inputs' nominal
values.

:func:`calibrate` samples the posterior (:func:`uq.bayes.sample_posterior`) and writes
``posterior.parquet`` and ``calibration.json``; :func:`library` ranks a finished
campaign's samples by their misfit to a test from their recorded test-article
frequencies and reweights them to the posterior where the weights allow.
"""

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from lvstab.errors import InputError, StorageError
from lvstab.storage import atomic_directory, write_json
from uq.bayes import Posterior, reweight, sample_posterior, summary
from uq.estimators import clopper_pearson
from workflows.campaigns.config import (
    FIELD_PREFIX,
    CampaignConfig,
    stiffness_expansion,
    stiffness_inputs,
)
from workflows.campaigns.modal_test import ModalTest, article_vehicle, build_article

MAC_FLOOR = 0.8  # below it a pairing is ambiguous
ESS_FLOOR = 50  # effective samples a reweighted library needs
QUANTILES = (0.05, 0.5, 0.95)
PREDICTIVE = 2000  # samples each predictive distribution is estimated from


@dataclass(frozen=True)
class StiffnessMap:
    """The stiffness inputs' values (`n x d_s`, in ``names``' order) to the log-multiplier
    of ``EI`` element by element (`n x n_elem`) that they make on the campaign's vehicle:
    ``log s`` everywhere, a segment's ``E_over_rho`` ratio on its elements (``EI = rhoA
    (E/rho)(I2/A)``), the field's values."""

    names: tuple[str, ...]
    n_elem: int
    columns: tuple  # per name: ("scale",), ("path", element masks, nominals, scaled), ("field",)
    expansion: object | None

    @classmethod
    def of(cls, config: CampaignConfig, vehicle) -> "StiffnessMap":
        from fem.flight.variants import resolve

        names = stiffness_inputs(config)
        if not names:
            raise InputError("parameters: the campaign has no stiffness input to calibrate "
                             "(allowed: stiffness_scale, segments/<name>/E_over_rho, "
                             "fields.stiffness)")
        mesh = vehicle.mesh
        columns, terms = [], 0
        for name in names:
            if name == "stiffness_scale":
                columns.append(("scale",))
            elif name.startswith(FIELD_PREFIX):
                columns.append(("field",))
                terms += 1
            else:
                target = resolve(vehicle.spec, name, scale=name in config.scaled)
                masks, nominals = [], []
                for (segment, _), nominal in zip(target.places, target.nominal(vehicle.spec),
                                                 strict=True):
                    masks.append(mesh.segment_of == segment)
                    nominals.append(float(nominal))
                columns.append(("path", np.array(masks), np.array(nominals),
                                name in config.scaled))
        field = config.field
        kl = stiffness_expansion(field, vehicle.spec) if field is not None and terms else None
        return cls(tuple(names), mesh.n_elem, tuple(columns), kl)

    def __call__(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(log_multiplier n x n_elem, ok n)``: a multiplier that is not positive or a
        value not finite makes its sample not ok (its row zero)."""
        x = np.atleast_2d(np.asarray(x, dtype=float))
        n = x.shape[0]
        lm = np.zeros((n, self.n_elem))
        ok = np.all(np.isfinite(x), axis=1)
        xs = np.where(np.isfinite(x), x, 1.0)
        coefficients = []
        for j, column in enumerate(self.columns):
            kind = column[0]
            if kind == "scale":
                ok &= xs[:, j] > 0
                lm += np.log(np.where(xs[:, j] > 0, xs[:, j], 1.0))[:, None]
            elif kind == "field":
                coefficients.append(xs[:, j])
            else:
                _, masks, nominals, scaled = column
                for mask, nominal in zip(masks, nominals, strict=True):
                    ratio = xs[:, j] if scaled else xs[:, j] / nominal
                    ok &= ratio > 0
                    lm += np.log(np.where(ratio > 0, ratio, 1.0))[:, None] * mask[None]
        if coefficients:
            lm += self.expansion.field(np.column_stack(coefficients))
        return np.where(ok[:, None], lm, 0.0), ok


@dataclass(frozen=True)
class Likelihood:
    """The log-likelihood of a test's measurements for stiffness input values (`n x
    d_s` -> `n`; ``-inf`` where the inputs make no vehicle), batched."""

    test: ModalTest
    article: object  # fem.flight.modal_survey.Article
    stiffness: StiffnessMap

    @property
    def measured(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Mode numbers, frequencies and standard deviations (Hz) of the test."""
        m = self.test.modes
        return (np.array([x.mode for x in m]), np.array([x.frequency_hz for x in m]),
                np.array([x.std_hz for x in m]))

    def modes(self, x: np.ndarray, extra: int = 0):
        """The article's modes ``1..highest + extra`` (shapes at the test's stations when
        it has shapes) and which samples are valid."""
        lm, ok = self.stiffness(x)
        shapes = self.test.shapes
        stations = None if shapes is None else shapes.stations
        return self.article.modes(lm, self.test.highest + extra, stations), ok

    def of_frequencies(self, frequency_hz: np.ndarray) -> np.ndarray:
        """The frequencies' part of the log-likelihood of model modes ``1..`` (`n x k`,
        ``k >= highest``)."""
        numbers, f_m, std = self.measured
        f = np.asarray(frequency_hz, dtype=float)[:, numbers - 1]
        if self.test.error == "lognormal":
            with np.errstate(divide="ignore", invalid="ignore"):
                r = (np.log(f) - np.log(f_m)) / (std / f_m)
        else:
            r = (f - f_m) / std
        ll = -0.5 * np.sum(r * r, axis=1)
        return np.where(np.isfinite(ll), ll, -np.inf)

    def of_shapes(self, shapes: np.ndarray) -> np.ndarray:
        """The shapes' part for model shapes (`n x k x n_stations`)."""
        test = self.test.shapes
        if test is None:
            return np.zeros(shapes.shape[0])
        total = np.zeros(shapes.shape[0])
        for mode, values in test.values.items():
            measured = np.asarray(values, dtype=float)
            model = shapes[:, mode - 1]
            scale = (model @ measured) / np.sum(model * model, axis=1)  # model fitted to test
            r = (measured[None] - scale[:, None] * model) / (test.std * np.abs(measured).max())
            total += -0.5 * np.sum(r * r, axis=1)
        return total

    def __call__(self, x: np.ndarray) -> np.ndarray:
        modes, ok = self.modes(x)
        ll = self.of_frequencies(modes.frequency_hz)
        if modes.shapes is not None:
            ll = ll + self.of_shapes(modes.shapes)
        return np.where(ok, ll, -np.inf)


def likelihood(config: CampaignConfig, vehicle_spec: dict, test: ModalTest,
               base: Path | None) -> Likelihood:
    """The test's likelihood over the campaign's stiffness inputs. The test's article
    must be the campaign's vehicle; a campaign without stiffness inputs is refused."""
    from fem.flight.spec import VehicleSpec
    from fem.flight.vehicle import Vehicle

    vehicle = Vehicle(VehicleSpec.model_validate(vehicle_spec))
    stiffness = StiffnessMap.of(config, vehicle)  # none to calibrate: refused here
    if article_vehicle(test, base).spec.model_dump(mode="json") != \
            vehicle.spec.model_dump(mode="json"):
        raise InputError(f"article.vehicle: expected the campaign's vehicle "
                         f"({config.vehicle!r}), got {test.article.vehicle!r}")
    return Likelihood(test, build_article(test, base, vehicle), stiffness)


def pairing(like: Likelihood, x: np.ndarray) -> list[dict]:
    """Each measured mode's pairing at the input values ``x`` (`d_s`): the model mode of
    its number and its frequency, the model mode nearest in frequency, and with shapes
    the MAC of the pairing, the best-MAC model mode and whether the pairing is
    ambiguous (MAC below :data:`MAC_FLOOR`, the best MAC on another mode, or two
    measured modes on one model mode)."""
    from fem.flight.modal_survey import mac

    modes, _ = like.modes(np.atleast_2d(x), extra=2)
    numbers, f_m, _ = like.measured
    f = modes.frequency_hz[0]
    shapes = like.test.shapes
    out, best_of = [], {}
    for k, fm in zip(numbers, f_m, strict=True):
        row = {"mode": int(k), "measured_hz": float(fm), "model_hz": float(f[k - 1]),
               "nearest_mode": int(np.argmin(np.abs(f - fm)) + 1)}
        reasons = []
        if row["nearest_mode"] != k:
            reasons.append(f"frequency nearest model mode {row['nearest_mode']}")
        if shapes is not None and k in shapes.values:
            m = mac(np.asarray(shapes.values[k], dtype=float)[None], modes.shapes[0])[0]
            row |= {"mac": float(m[k - 1]), "best_mode": int(np.argmax(m) + 1),
                    "best_mac": float(m.max())}
            best_of.setdefault(row["best_mode"], []).append(int(k))
            if m[k - 1] < MAC_FLOOR:
                reasons.append(f"MAC {m[k - 1]:.2f} below {MAC_FLOOR}")
            if row["best_mode"] != k:
                reasons.append(f"best MAC on model mode {row['best_mode']}")
        row["reasons"] = reasons
        out.append(row)
    for model_mode, measured in best_of.items():
        if len(measured) > 1:
            for row in out:
                if row["mode"] in measured:
                    row["reasons"].append(f"measured modes {measured} on model mode "
                                          f"{model_mode}")
    for row in out:
        row["ambiguous"] = bool(row["reasons"])
    return out


def predictive(like: Likelihood, x: np.ndarray, seed: int) -> list[dict]:
    """The predictive distribution of each measured frequency under the samples ``x``
    (`n x d_s`): the model's (mean, std, 5/50/95 %) and a new measurement's (the
    model's plus the test's error), beside the measured value."""
    rng = np.random.default_rng(seed)
    modes, ok = like.modes(x)
    numbers, f_m, std = like.measured
    out = []
    for j, k in enumerate(numbers):
        f = modes.frequency_hz[ok, k - 1]
        noise = rng.standard_normal(f.size)
        new = f * np.exp(std[j] / f_m[j] * noise) if like.test.error == "lognormal" \
            else f + std[j] * noise
        q = np.quantile(new, QUANTILES)
        out.append({"mode": int(k), "measured_hz": float(f_m[j]), "std_hz": float(std[j]),
                    "model": summary(f), "measurement_q05": float(q[0]),
                    "measurement_q95": float(q[2]),
                    "z": float((f_m[j] - f.mean()) / np.hypot(f.std(), std[j]))})
    return out


def prior_summary(config: CampaignConfig, names: list[str]) -> dict:
    """Mean, std and 5/50/95 % quantiles of each input's prior marginal."""
    space = config.space
    out = {}
    for name in names:
        f = space.frozen[space.names.index(name)]
        q = f.ppf(np.array(QUANTILES))
        out[name] = {"mean": float(f.mean()), "std": float(f.std()), "q05": float(q[0]),
                     "q50": float(q[1]), "q95": float(q[2])}
    return out


def thinned(post: Posterior, samples: int | None) -> np.ndarray:
    """Indices of ``samples`` rows spread evenly over the flattened chains (all: None)."""
    n = post.values.shape[0]
    if samples is None or samples >= n:
        return np.arange(n)
    return np.unique(np.linspace(0, n - 1, samples).round().astype(int))


def calibrate(config: CampaignConfig, vehicle_spec: dict, test: ModalTest, out: str | Path,
              *, base: Path | None = None, test_base: Path | None = None,
              samples: int | None = None, seed: int | None = None, target_ess: float = 400.0,
              max_steps: int = 20000, library_dir: str | Path | None = None,
              progress=None) -> dict:
    """Sample the posterior of ``config``'s stiffness inputs given ``test`` and write
    ``out/posterior.parquet`` and ``out/calibration.json`` (atomically: the directory
    whole or nothing); with ``library_dir`` (a finished campaign of this prior) also its
    reweighting (:func:`library`) and the prior campaign's path, for the report."""
    config = config.bound(vehicle_spec)
    like = likelihood(config, vehicle_spec, test, test_base)
    out = Path(out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise StorageError(f"{out}: exists and is not empty")
    lib = None
    if library_dir is not None:
        lib = library(library_dir, test, test_base)
    names = list(like.stiffness.names)
    space = config.space.subspace(names)
    seed = config.design.seed if seed is None else int(seed)
    started = time.perf_counter()
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # small batches: one thread is as fast, and shares the machine
    try:
        post = sample_posterior(like, space, seed=seed, target_ess=target_ess,
                                max_steps=max_steps, progress=progress)
    finally:
        torch.set_num_threads(threads)
    seconds = time.perf_counter() - started
    keep = thinned(post, samples)
    steps, walkers = post.z.shape[:2]
    frame = pd.DataFrame(post.values[keep], columns=names)
    frame["log_likelihood"] = post.log_likelihood[keep]
    frame["step"] = keep // walkers + post.burn
    frame["walker"] = keep % walkers
    prior_x = space.from_unit(np.full((1, len(names)), 0.5))[0]  # the prior medians
    post_mean = post.values.mean(axis=0)
    result = {
        "inputs": names,
        "prior": prior_summary(config, names),
        "posterior": {n: summary(post.values[:, j]) for j, n in enumerate(names)},
        "ess": dict(zip(names, post.ess.tolist(), strict=True)),
        "rhat": dict(zip(names, post.rhat.tolist(), strict=True)),
        "acceptance": {"mean": float(post.acceptance.mean()),
                       "min": float(post.acceptance.min()),
                       "max": float(post.acceptance.max())},
        "converged": post.converged, "target_ess": target_ess,
        "sampler": {"name": "emcee ensemble (stretch move)", "walkers": int(walkers),
                    "burn": int(post.burn), "steps": int(steps),
                    "evaluations": int(post.evaluations), "seconds": round(seconds, 2),
                    "seed": seed},
        "mac": {"prior_median": pairing(like, prior_x),
                "posterior_mean": pairing(like, post_mean)},
        "predictive": {"prior": predictive(like, space.sample(PREDICTIVE, method="mc",
                                                              seed=seed), seed),
                       "posterior": predictive(like, post.values[thinned(post, PREDICTIVE)],
                                               seed)},
        "test": test.model_dump(mode="json", exclude_none=True),
        "article": test.article_key(),
        "campaign": config.normalised(),
        "samples": len(keep),
        "library": lib,
        "prior_campaign": None if library_dir is None else str(Path(library_dir).resolve()),
        "versions": _versions(),
    }
    _write(out, frame, result)
    return result


def _versions() -> dict:
    from workflows.campaigns.directory import _versions as versions

    return versions()


def _write(out: Path, frame: pd.DataFrame, result: dict) -> None:
    with atomic_directory(out) as staging:
        frame.to_parquet(staging / "posterior.parquet", index=False)
        write_json(staging / "calibration.json", result)


def library(path: str | Path, test: ModalTest, test_base: Path | None = None, *,
            top: int = 10, floor: int = ESS_FLOOR) -> dict:
    """A finished campaign's samples ranked by their misfit to ``test`` (``chi2 = -2 log
    L`` of the frequencies the campaign recorded; shapes are not recorded) and, where
    the importance weights' effective sample size reaches ``floor``, the campaign
    reweighted to the posterior: the stiffness inputs' posterior mean, std and
    quantiles and ``P(onset < M_req)`` with an interval at the effective sample size."""
    from uq.estimators import failures
    from workflows.campaigns.columns import onsets, test_frequency_columns
    from workflows.campaigns.directory import open_campaign

    campaign = open_campaign(path)
    config = campaign.config
    record = config.test_article
    if record is None:
        raise InputError(f"--library: {path}: the campaign records no test-article "
                         "frequencies (made before they were recorded, or with "
                         "test_article: null)")
    if record.key() != test.article_key():
        raise InputError(f"--library: {path}: the campaign's test article "
                         f"{record.key()} is not the test's {test.article_key()}")
    if test.highest > record.modes:
        raise InputError(f"modes: the campaign records modes 1..{record.modes}, the test "
                         f"measures mode {test.highest}")
    from fem.flight.spec import VehicleSpec
    from fem.flight.vehicle import Vehicle

    vehicle = Vehicle(VehicleSpec.model_validate(campaign.vehicle))
    stiffness = StiffnessMap.of(config, vehicle)  # none to calibrate: refused here
    like = Likelihood(test, build_article(test, test_base, vehicle), stiffness)
    names = list(stiffness.names)
    results = campaign.results()
    if len(results) < len(campaign.samples):
        raise InputError(f"--library: {path}: {len(campaign.samples) - len(results)} samples "
                         "not computed yet (lvstab campaign resume)")
    f = results[list(test_frequency_columns(record.modes))].to_numpy(dtype=float)
    ll = like.of_frequencies(f)
    order = np.argsort(-ll, kind="stable")
    ranking = [{"sample": int(results["sample"].iloc[i]), "chi2": float(-2 * ll[i]),
                **{n: float(results[n].iloc[i]) for n in names}} for i in order[:top]]
    w = reweight(ll)
    out = {"campaign": str(Path(path).resolve()), "samples": len(results),
           "ranking": ranking, "ess": w.ess, "floor": floor}
    if w.ess < floor:
        out["refused"] = (f"the weights' effective sample size {w.ess:.1f} is below "
                          f"{floor}: the test is too informative for this campaign's "
                          "samples; calibrate by MCMC instead")
        return out
    x = results[names].to_numpy(dtype=float)
    fail = failures(results["onset_mach"].to_numpy(float), results["censored"].to_numpy(bool),
                    config.m_req) & np.isfinite(onsets(results))
    p = float(np.sum(w.weights * fail))
    low, high = clopper_pearson(round(p * w.ess), max(1, round(w.ess)))
    out["posterior"] = {n: summary(x[:, j], w.weights) for j, n in enumerate(names)}
    out["mean_std_error"] = {n: float(w.std(x[:, j]) / np.sqrt(w.ess))
                             for j, n in enumerate(names)}
    out["probability"] = {"m_req": config.m_req, "prior": float(fail.mean()),
                          "posterior": p, "posterior_interval": [low, high],
                          "interval": "Clopper-Pearson at the effective sample size"}
    return out
