"""Campaign files (``docs/campaign-format.md``), validated with pydantic.

The spec's section 11 example is accepted unchanged; :func:`default_campaign` is the
spec's section 10 campaign, used when no file is given.

Beside the five named parameters, a campaign may vary any numeric field of its
vehicle file by path (``segments/stage 2/E_over_rho``; ``scale: true`` makes the
draw a multiplier of the file's value) and a lognormal random field of the
stiffness (``fields.stiffness``), whose Karhunen-Loeve coefficients
(``fields/stiffness/1`` ...) are standard normal inputs like the others. Paths and
the number of coefficients depend on the vehicle: :meth:`CampaignConfig.bound`
checks the one and fixes the other, and a campaign stores the bound config.
"""

import hashlib
import json
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field, field_validator, model_validator

from fem.flight.ascent.parameters import NAMES
from fem.flight.definition.model_form import ModelForm
from lvstab.errors import InputError
from lvstab.schema import Strict, load_model, require_below, validate
from uq.distributions import Distribution, Normal, check_correlation
from uq.space import InputSpace
from workflows.campaigns.modal_test import SuspendedBoundary, article_key, propellant_load
from workflows.campaigns.stiffness_field import (
    FIELD_KEYS_BEFORE,
    FIELD_PREFIX,
    Fields,
    StiffnessField,
    coefficient_names,
    stiffness_expansion,
)
from workflows.campaigns.task import TaskSettings


class Design(Strict):
    # posterior: the stiffness inputs from a calibration's posterior.parquet (path), the
    # other inputs drawn from their prior given them (docs/calibration.md)
    method: Literal["mc", "lhs", "sobol", "posterior"] = "lhs"
    samples: int = Field(512, ge=1, le=10**8)  # parts on disk; the cluster sets the pace
    seed: int = Field(2026, ge=0)
    path: str | None = None  # the posterior's parquet file (relative to the campaign file)

    @model_validator(mode="after")
    def _posterior_path(self) -> "Design":
        if (self.method == "posterior") != (self.path is not None):
            raise ValueError("path: expected a posterior.parquet file with method: posterior "
                             f"and only then, got method {self.method!r}, path {self.path!r}")
        return self


class TestArticleRecord(Strict):
    """The test article whose frequencies every sample records (``test_frequency_k``):
    the vehicle at rest at a propellant load, free-free or suspended (docs/calibration.md)."""

    __test__ = False  # not a pytest class
    propellant: Literal["full", "empty"] | float = "full"
    boundary: Literal["free-free"] | SuspendedBoundary = "free-free"
    modes: int = Field(3, ge=1, le=20)

    @field_validator("propellant")
    @classmethod
    def _fraction(cls, value):
        propellant_load(value)
        return value

    def key(self) -> dict:
        """The article as a test names it (:meth:`ModalTest.article_key`)."""
        return article_key(self.propellant, self.boundary)


class MachRange(Strict):
    min: float = Field(0.05, ge=0)
    max: float = Field(2.8, gt=0)

    @model_validator(mode="after")
    def _ordered(self) -> "MachRange":
        require_below(self, "min", "max")
        return self


class SolverOptions(Strict):
    """The campaign file's ``solver`` block (the onset kernel's options, not a solver)."""

    method: Literal["reduced", "full"] = "reduced"
    modes: int = Field(16, ge=4, le=100)
    chunk: int = Field(16, ge=1, le=4096)  # samples per task
    gradients: bool = False  # also store dM*/dtheta (columns d_onset_d_<name>)
    margin_points: int = Field(30, ge=2, le=500)  # a controlled vehicle's margin states
    # also bending modes 1..branches' own onsets (columns branch_<k>_onset_mach, ...)
    branches: int = Field(0, ge=0, le=6)
    # a controlled vehicle also flown in time, lift-off to burnout (columns time_*,
    # docs/simulate.md): a 1 degree attitude error, diverged or not, the peaks
    time_domain: bool = False


class CampaignConfig(Strict):
    vehicle: str = "default"
    parameters: dict[str, Distribution] = Field(default_factory=dict)  # or a field alone
    scaled: list[str] = Field(default_factory=list)  # the paths given with scale: true
    correlation: list[list[float]] | None = None
    fields: Fields | None = None
    design: Design = Design()
    mach: MachRange = MachRange()
    m_req: float = Field(0.9, gt=0)
    solver: SolverOptions = SolverOptions()
    model: ModelForm | None = None  # the model form; None: the vehicle file's own
    # every sample's test-article frequencies (docs/calibration.md); null: none
    test_article: TestArticleRecord | None = TestArticleRecord()

    @model_validator(mode="before")
    @classmethod
    def _scale_flags(cls, data):
        """``scale: true`` inside a parameter's entry goes to ``scaled``."""
        if isinstance(data, dict) and isinstance(data.get("parameters"), dict):
            parameters, scaled = {}, list(data.get("scaled") or [])
            for name, entry in data["parameters"].items():
                if isinstance(entry, dict) and "scale" in entry:
                    entry = dict(entry)
                    flag = entry.pop("scale")
                    if not isinstance(flag, bool):
                        raise ValueError(f"parameters.{name}.scale: expected true or false, "
                                         f"got {flag!r}")
                    if flag and name not in scaled:
                        scaled.append(name)
                parameters[name] = entry
            data = {**data, "parameters": parameters, "scaled": scaled}
        return data

    @field_validator("parameters")
    @classmethod
    def _known_names(cls, value: dict) -> dict:
        for name in value:
            if name not in NAMES and "/" not in name:
                raise ValueError(f"unknown parameter {name!r}; allowed: {', '.join(NAMES)}, "
                                 "or a vehicle field by path such as 'segments/stage 2/"
                                 "E_over_rho'")
            if name.startswith("fields/"):
                raise ValueError(f"parameters: {name!r}: field coefficients come from the "
                                 "fields key, not from parameters")
        return value

    @model_validator(mode="after")
    def _consistent(self) -> "CampaignConfig":
        if not self.parameters and self.field is None:
            raise ValueError("parameters: at least one uncertain input is needed (a "
                             "parameter, or a stiffness field under fields.stiffness)")
        for name in self.scaled:
            if name not in self.parameters or "/" not in name:
                raise ValueError(f"parameters.{name}.scale: only for vehicle paths (the "
                                 "named parameters are multipliers or absolute already)")
        if self.correlation is not None:
            try:
                check_correlation(self.correlation, list(self.parameters))
            except ValueError as exc:
                raise ValueError(f"correlation: {exc}") from None
        if not self.mach.min < self.m_req <= self.mach.max:
            raise ValueError(f"m_req: expected within mach.min..mach.max "
                             f"({self.mach.min}..{self.mach.max}), got {self.m_req}")
        return self

    @property
    def paths(self) -> list[str]:
        """The parameters that are vehicle paths."""
        return [name for name in self.parameters if "/" in name]

    @property
    def field(self) -> StiffnessField | None:
        return None if self.fields is None else self.fields.stiffness

    @property
    def field_names(self) -> list[str]:
        """The stiffness field's coefficients, ``fields/stiffness/1`` ... (bound)."""
        f = self.field
        if f is None:
            return []
        if f.terms is None:
            raise InputError("fields.stiffness: the number of terms depends on the vehicle's "
                             "mesh; bind the config to its vehicle (CampaignConfig.bound)")
        return coefficient_names(f.terms)

    @property
    def names(self) -> list[str]:
        """Every input, in column order: the parameters, then the field coefficients."""
        return [*self.parameters, *self.field_names]

    @property
    def extra_inputs(self) -> list[str]:
        """The inputs beyond the five named parameters (their own result columns)."""
        return [name for name in self.names if name not in NAMES]

    def bound(self, vehicle: dict) -> "CampaignConfig":
        """The config checked against its vehicle (a spec dict): every path names a
        numeric field (:func:`fem.flight.ascent.variants.resolve`, one-line error with the
        nearest ones), and the stiffness field's ``terms`` fixed by its
        ``variance_share`` on the vehicle's mesh."""
        from fem.flight.ascent.variants import resolve
        from fem.flight.definition.spec import VehicleSpec

        if vehicle.get("kind") == "databook":  # workflows/campaigns/databook.py
            from workflows.campaigns.databook import check_book_config

            check_book_config(self, vehicle)
            return self.model_copy(update={"test_article": None})
        spec = VehicleSpec.model_validate(vehicle)
        if self.solver.time_domain and spec.control is None:
            raise InputError("solver.time_domain: the vehicle has no control block (the time "
                             "columns are a controlled vehicle's)")
        if spec.flight.trajectory == "gravity_turn" and "flight/alpha0_deg" in self.paths:
            raise InputError("parameters: flight/alpha0_deg: a trim angle with the vehicle's "
                             "gravity_turn is not modelled (the turn assumes zero angle of "
                             "attack); vary it on a vertical trajectory")
        for path in self.paths:
            try:
                resolve(spec, path, scale=path in self.scaled)
            except InputError as exc:
                raise InputError(f"parameters: {exc}") from None
        f = self.field
        if f is None or f.terms is not None:
            return self
        expansion = stiffness_expansion(f, spec)
        data = self.normalised()
        data["fields"]["stiffness"]["terms"] = expansion.terms
        return validate(CampaignConfig, data)

    def task_settings(self) -> tuple[TaskSettings, dict]:
        """The settings and Mach range as the worker task takes them (the model form
        ``None`` for the vehicle file's own)."""
        variants = None
        if self.extra_inputs:
            variants = {"paths": self.paths, "scaled": list(self.scaled),
                        "field": None if self.field is None else self.field.model_dump()}
        settings = TaskSettings(
            **self.solver.model_dump(),
            model=None if self.model is None else self.model.model_dump(),
            test_article=None if self.test_article is None else self.test_article.model_dump(),
            variants=variants)
        return settings, self.mach.model_dump()

    def correlation_matrix(self) -> np.ndarray | None:
        return None if self.correlation is None else np.asarray(self.correlation, dtype=float)

    @property
    def space(self) -> InputSpace:
        """The uncertain inputs as ``uq`` and ``surrogates`` take them."""
        extra = len(self.field_names)
        marginals = (*self.parameters.values(),
                     *(Normal(dist="normal", mean=0.0, std=1.0) for _ in range(extra)))
        R = self.correlation_matrix()
        if R is not None and extra:  # the coefficients are independent of the rest
            R = np.block([[R, np.zeros((R.shape[0], extra))],
                          [np.zeros((extra, R.shape[0])), np.eye(extra)]])
        return InputSpace(tuple(self.names), marginals, R)

    def normalised(self) -> dict:
        """Every field explicit, in a canonical form (what a campaign directory stores).

        ``solver.gradients`` and ``solver.branches`` appear only when on, and ``fields``
        only when given, so
        that campaigns made before them keep their hash; ``scale: true`` stays inside
        its parameter's entry, as written.
        """
        data = json.loads(self.model_dump_json())
        if not data["solver"]["gradients"]:
            del data["solver"]["gradients"]
        if not data["solver"]["branches"]:  # campaigns made before the key: as they were
            del data["solver"]["branches"]
        if data["test_article"] is None:  # a campaign made before the key: as it was
            del data["test_article"]
        if data["design"]["path"] is None:
            del data["design"]["path"]
        if data["fields"] is None:
            del data["fields"]
        elif data["fields"]["stiffness"]:  # a key at its earlier meaning: left out, as then
            field = data["fields"]["stiffness"]
            for key, before in FIELD_KEYS_BEFORE.items():
                if field[key] == before:
                    del field[key]
        for name in data.pop("scaled"):
            data["parameters"][name]["scale"] = True
        return data

    def digest(self, vehicle: dict) -> str:
        """SHA-256 of the normalised config and the vehicle it runs on."""
        text = json.dumps({"config": self.normalised(), "vehicle": vehicle}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()


DEFAULT = {
    "vehicle": "default",
    "parameters": {
        "stiffness_scale": {"dist": "normal", "mean": 1.0, "std": 0.05},
        "normal_force_scale": {"dist": "normal", "mean": 1.0, "std": 0.10},
        "nose_drag_scale": {"dist": "normal", "mean": 1.0, "std": 0.10},
        "friction_scale": {"dist": "normal", "mean": 1.0, "std": 0.10},
        "chamber_pressure": {"dist": "normal", "mean": 7.0e6, "std": 0.245e6},
    },
    "correlation": None,
    "design": {"method": "lhs", "samples": 512, "seed": 2026},
    "mach": {"min": 0.05, "max": 2.8},
    "m_req": 0.9,
}


def default_campaign() -> CampaignConfig:
    """The spec's section 10 campaign: five independent normals, LHS, 512 samples."""
    return validate(CampaignConfig, DEFAULT, prefix="default campaign: ")


def load_campaign(path: str | Path | None) -> tuple[CampaignConfig, Path | None]:
    """A campaign file (and its folder, against which a relative vehicle path is
    resolved), or the default campaign for ``None``."""
    if path is None:
        return default_campaign(), None
    return load_model(CampaignConfig, path), Path(path).resolve().parent


def with_overrides(config: CampaignConfig, *, samples: int | None = None,
                   seed: int | None = None, chunk: int | None = None,
                   gradients: bool | None = None) -> CampaignConfig:
    """The config with ``--samples``, ``--seed``, ``--chunk`` and ``--gradients`` applied
    (validated)."""
    data = config.normalised()
    if gradients is not None:
        data["solver"]["gradients"] = gradients
    if samples is not None:
        data["design"]["samples"] = samples
    if seed is not None:
        data["design"]["seed"] = seed
    if chunk is not None:
        data["solver"]["chunk"] = chunk
    return validate(CampaignConfig, data)


def stiffness_inputs(config: CampaignConfig) -> list[str]:
    """The campaign's inputs a modal test informs: ``stiffness_scale``, the segment
    ``E_over_rho`` paths, the stiffness field's coefficients (in column order)."""
    return [n for n in config.names if n == "stiffness_scale" or n.startswith(FIELD_PREFIX)
            or (n.startswith("segments/") and n.endswith("/E_over_rho"))]
