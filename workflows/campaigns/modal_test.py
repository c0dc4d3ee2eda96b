"""Modal test files (``docs/modal-test-format.md``), validated with pydantic, and
synthetic tests written from a vehicle.

A test names its article (a vehicle and its propellant load), its boundary
(free-free or a soft suspension), the measured modes (number, frequency, standard
deviation) and optionally their shapes at stations. Mode ``k`` is the ``k``-th mode
above the two rigid-body (or suspension) modes (:mod:`fem.flight.studies.modal_survey`).
"""

from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field, field_validator, model_validator

from lvstab.errors import InputError
from lvstab.schema import Strict, load_model, validate


def propellant_load(value) -> float:
    """A test article's propellant (``full``, ``empty`` or the fraction on board, checked)
    as the fraction on board."""
    if not isinstance(value, str) and not 0.0 <= value <= 1.0:
        raise ValueError(f"expected full, empty or a fraction 0..1, got {value!r}")
    return {"full": 1.0, "empty": 0.0}.get(value, value)


def suspension_of(boundary):
    """A boundary (``free-free`` or a :class:`SuspendedBoundary`) as the article's
    :class:`fem.flight.studies.modal_survey.Suspension` (``None`` free-free)."""
    from fem.flight.studies.modal_survey import Suspension

    if isinstance(boundary, str):
        return None
    s = boundary.suspended
    return Suspension(s.stiffness, s.station)


def article_key(propellant, boundary) -> dict:
    """A test article as tests and campaigns name it (vehicle excluded)."""
    return {"propellant": propellant,
            "boundary": boundary if isinstance(boundary, str) else boundary.model_dump()}


class TestArticleSpec(Strict):
    __test__ = False  # not a pytest class
    vehicle: str = "default"  # a built-in vehicle or a vehicle file (relative to the test)
    propellant: Literal["full", "empty"] | float = "full"  # or the fraction on board

    @field_validator("propellant")
    @classmethod
    def _fraction(cls, value):
        propellant_load(value)
        return value

    @property
    def load(self) -> float:
        """The fraction of propellant on board."""
        return propellant_load(self.propellant)


class Suspended(Strict):
    stiffness: float = Field(gt=0)  # N/m
    station: float = Field(ge=0)  # m from the nose


class SuspendedBoundary(Strict):
    suspended: Suspended


class MeasuredMode(Strict):
    mode: int = Field(ge=1, le=50)
    frequency_hz: float = Field(gt=0)
    std_hz: float = Field(gt=0)


class Shapes(Strict):
    stations: list[float] = Field(min_length=2)
    values: dict[int, list[float]]
    std: float = Field(gt=0, le=1)  # relative to the mode's largest measured deflection

    @model_validator(mode="after")
    def _sizes(self) -> "Shapes":
        for mode, row in self.values.items():
            if len(row) != len(self.stations):
                raise ValueError(f"values.{mode}: expected {len(self.stations)} values (one "
                                 f"per station), got {len(row)}")
            if not np.all(np.isfinite(row)) or not np.any(np.asarray(row) != 0):
                raise ValueError(f"values.{mode}: expected finite values, not all zero")
        return self


class ModalTest(Strict):
    article: TestArticleSpec = TestArticleSpec()
    boundary: Literal["free-free"] | SuspendedBoundary = "free-free"
    modes: list[MeasuredMode] = Field(min_length=1)
    shapes: Shapes | None = None
    # the frequencies' error: normal (std_hz) or lognormal (log-std std_hz / frequency_hz)
    error: Literal["normal", "lognormal"] = "normal"

    @model_validator(mode="after")
    def _consistent(self) -> "ModalTest":
        numbers = [m.mode for m in self.modes]
        if len(set(numbers)) != len(numbers):
            raise ValueError(f"modes: each mode once, got {numbers}")
        if self.shapes is not None:
            unknown = sorted(set(self.shapes.values) - set(numbers))
            if unknown:
                raise ValueError(f"shapes.values: mode {unknown[0]} has no measured frequency "
                                 f"(allowed: the modes {sorted(numbers)})")
        return self

    @property
    def suspension(self):
        return suspension_of(self.boundary)

    @property
    def highest(self) -> int:
        return max(m.mode for m in self.modes)

    def article_key(self) -> dict:
        """What the test article is, as a campaign records it (vehicle excluded)."""
        return article_key(self.article.propellant, self.boundary)


def load_modal_test(path: str | Path) -> tuple[ModalTest, Path]:
    """A test file and its folder (a relative vehicle path is resolved against it)."""
    return load_model(ModalTest, path), Path(path).resolve().parent


def article_vehicle(test: ModalTest, base: Path | None):
    """The vehicle the test names as its article (:class:`fem.flight.definition.vehicle.Vehicle`): a
    built-in one or a file relative to ``base``; one that cannot be read is a one-line
    :class:`InputError`."""
    from fem.flight.definition.spec import BUILT_IN, load_vehicle_spec
    from fem.flight.definition.vehicle import Vehicle

    name = test.article.vehicle
    path = Path(name)
    if name not in BUILT_IN and base is not None and not path.is_absolute():
        path = base / path
    try:
        return Vehicle(load_vehicle_spec(name if name in BUILT_IN else path))
    except InputError as exc:
        raise InputError(f"article.vehicle: {exc}") from None


def build_article(test: ModalTest, base: Path | None, vehicle=None):
    """The test's :class:`fem.flight.studies.modal_survey.Article` (``vehicle``: the
    :class:`fem.flight.definition.vehicle.Vehicle` to use instead of the test's own); a
    test article that cannot be built is a one-line :class:`InputError`."""
    from fem.flight.studies.modal_survey import Article

    if vehicle is None:
        vehicle = article_vehicle(test, base)
    article = Article.of(vehicle, test.article.load, test.suspension)
    if test.shapes is not None:
        article.stations_checked(test.shapes.stations)
    ndof = vehicle.mesh.ndof
    if test.highest > ndof - 2:
        raise InputError(f"modes: expected mode numbers 1..{ndof - 2} of the article's mesh, "
                         f"got {test.highest}")
    return article


def synthetic_test(vehicle, *, modes: int, std_hz: float, seed: int, load: float = 1.0,
                   suspension=None, stations=None, shape_std: float = 0.05,
                   error: str = "normal", vehicle_name: str = "default") -> dict:
    """A test of ``vehicle`` (the "true" article, e.g. a perturbed vehicle): modes
    ``1..modes`` with noise of ``std_hz`` (normal, or lognormal of log-std ``std_hz /
    f``), and with ``stations`` their shapes with noise ``shape_std`` relative to each
    mode's largest deflection; ``vehicle_name`` is what the file names as its article
    (the model the test will calibrate)."""
    from fem.flight.studies.modal_survey import Article

    rng = np.random.default_rng(seed)
    article = Article.of(vehicle, load, suspension)
    true = article.modes(np.zeros((1, article.n_elem)), modes, stations)
    f = true.frequency_hz[0]
    noise = rng.standard_normal(modes)
    measured = f * np.exp(std_hz / f * noise) if error == "lognormal" else f + std_hz * noise
    data = {"article": {"vehicle": vehicle_name,
                        "propellant": {1.0: "full", 0.0: "empty"}.get(load, load)},
            "boundary": "free-free" if suspension is None else
            {"suspended": {"stiffness": suspension.stiffness, "station": suspension.station}},
            "modes": [{"mode": k + 1, "frequency_hz": round(float(measured[k]), 4),
                       "std_hz": std_hz} for k in range(modes)],
            "error": error}
    if stations is not None:
        shapes = true.shapes[0] + shape_std * rng.standard_normal(true.shapes[0].shape)
        data["shapes"] = {"stations": [float(x) for x in stations],
                          "values": {k + 1: [round(float(v), 4) for v in shapes[k]]
                                     for k in range(modes)},
                          "std": shape_std}
    return validate(ModalTest, data).model_dump(exclude_none=True)
