"""Campaign files (``docs/campaign-format.md``), validated with pydantic.

The spec's section 11 example is accepted unchanged; :func:`default_campaign` is the
spec's section 10 campaign, used when no file is given.
"""

import hashlib
import json
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field, field_validator, model_validator

from fem.flight.model_form import ModelForm
from fem.flight.parameters import NAMES
from lvstab.schema import Strict, load_model, require_below, validate
from uq.distributions import Distribution, check_correlation
from uq.space import InputSpace


class Design(Strict):
    method: Literal["mc", "lhs", "sobol"] = "lhs"
    samples: int = Field(512, ge=1, le=10**8)  # parts on disk; the cluster sets the pace
    seed: int = Field(2026, ge=0)


class MachRange(Strict):
    min: float = Field(0.05, ge=0)
    max: float = Field(2.8, gt=0)

    @model_validator(mode="after")
    def _ordered(self) -> "MachRange":
        require_below(self, "min", "max")
        return self


class Solver(Strict):
    method: Literal["reduced", "full"] = "reduced"
    modes: int = Field(16, ge=4, le=100)
    chunk: int = Field(16, ge=1, le=4096)  # samples per task
    gradients: bool = False  # also store dM*/dtheta (columns d_onset_d_<name>)


class CampaignConfig(Strict):
    vehicle: str = "default"
    parameters: dict[str, Distribution]
    correlation: list[list[float]] | None = None
    design: Design = Design()
    mach: MachRange = MachRange()
    m_req: float = Field(0.9, gt=0)
    solver: Solver = Solver()
    model: ModelForm | None = None  # the model form; None: the vehicle file's own

    @field_validator("parameters")
    @classmethod
    def _known_names(cls, value: dict) -> dict:
        if not value:
            raise ValueError("at least one uncertain parameter is needed")
        for name in value:
            if name not in NAMES:
                raise ValueError(f"unknown parameter {name!r}; allowed: {', '.join(NAMES)}")
        return value

    @model_validator(mode="after")
    def _consistent(self) -> "CampaignConfig":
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
    def names(self) -> list[str]:
        return list(self.parameters)

    def task_settings(self) -> tuple[dict, dict]:
        """The solver and Mach range as the worker task takes them (the model form
        under ``solver["model"]``: ``None`` for the vehicle file's own)."""
        solver = self.solver.model_dump()
        solver["model"] = None if self.model is None else self.model.model_dump()
        return solver, self.mach.model_dump()

    def correlation_matrix(self) -> np.ndarray | None:
        return None if self.correlation is None else np.asarray(self.correlation, dtype=float)

    @property
    def space(self) -> InputSpace:
        """The uncertain inputs as ``uq`` and ``surrogates`` take them."""
        return InputSpace(tuple(self.parameters), tuple(self.parameters.values()),
                          self.correlation_matrix())

    def normalised(self) -> dict:
        """Every field explicit, in a canonical form (what a campaign directory stores).

        ``solver.gradients`` appears only when on, so that campaigns made before it
        existed keep their hash.
        """
        data = json.loads(self.model_dump_json())
        if not data["solver"]["gradients"]:
            del data["solver"]["gradients"]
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
