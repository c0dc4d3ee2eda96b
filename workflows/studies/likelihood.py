"""The likelihood of a modal test given a campaign's stiffness inputs (docs/calibration.md).

The stiffness inputs (``stiffness_scale``, segment ``E_over_rho`` paths, the stiffness
field's Karhunen-Loeve coefficients) become a log-multiplier of ``EI`` element by element
(:class:`StiffnessMap`). The likelihood of a test (:class:`Likelihood`) is that of its
measured frequencies (normal errors of ``std_hz``, or lognormal ones of log-std
``std_hz / f``) and, when given, of its shapes (the model's shape scaled to the measured
one by least squares, residuals normal with ``std`` times the mode's largest measured
deflection); model modes are paired with measured ones by number (the ``k``-th mode
above the rigid-body modes), and the modal assurance criterion of that pairing is
reported (:func:`pairing`); the posterior predictive of each frequency
(:func:`predictive`). The test article is the campaign's vehicle at the test's
propellant load and boundary (:mod:`fem.flight.studies.modal_survey`), evaluated at the other
inputs' nominal values.
"""

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lvstab.errors import InputError
from uq.bayes import summary
from workflows.campaigns.config import CampaignConfig, stiffness_inputs
from workflows.campaigns.modal_test import ModalTest, article_vehicle, build_article
from workflows.campaigns.stiffness_field import FIELD_PREFIX, stiffness_expansion

MAC_FLOOR = 0.8  # below it a pairing is ambiguous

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
        from fem.flight.ascent.variants import resolve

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
    article: object  # fem.flight.studies.modal_survey.Article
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
    from fem.flight.definition.spec import VehicleSpec
    from fem.flight.definition.vehicle import Vehicle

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
    from fem.flight.studies.modal_survey import mac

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
