"""Strict pydantic models for the project's YAML files, with one-line errors.

Every model forbids unknown keys (naming the allowed ones), rejects NaN and infinity,
and :func:`load_model` turns the first validation error into an :class:`InputError`
of the form ``field.path: problem (got value)``.
"""

from pathlib import Path
from typing import Any, TypeVar

import yaml
from pydantic import BaseModel, ConfigDict, ValidationError, model_validator

from lvstab.errors import InputError

T = TypeVar("T", bound=BaseModel)


class Strict(BaseModel):
    """Base of every file model: unknown keys and non-finite numbers are errors."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)

    @model_validator(mode="before")
    @classmethod
    def _known_keys(cls, data: Any) -> Any:
        if isinstance(data, dict):
            allowed = set(cls.model_fields)
            unknown = [k for k in data if k not in allowed]
            if unknown:
                raise ValueError(f"unknown key {unknown[0]!r}; allowed: "
                                 + ", ".join(cls.model_fields))
        return data


def require_below(model: BaseModel, low: str, high: str) -> None:
    """Raise unless field ``low`` is strictly below field ``high`` (for validators)."""
    a, b = getattr(model, low), getattr(model, high)
    if not a < b:
        raise ValueError(f"{low} must be below {high}, got {a} and {b}")


def _describe(error: dict) -> str:
    where = ".".join(str(part) for part in error["loc"])
    message = error["msg"].removeprefix("Value error, ")
    if error["type"] == "missing":
        return f"{where}: required field is missing"
    if error["type"] in ("value_error", "assertion_error"):
        return f"{where}: {message}" if where else message  # whole-file checks name their field
    return f"{where}: {message} (got {error.get('input')!r})"


def validate(model: type[T], data: Any, *, prefix: str = "") -> T:
    """``model.model_validate(data)`` with the first error as a one-line ``InputError``."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise InputError(prefix + _describe(exc.errors()[0])) from None


def read_yaml(path: str | Path) -> Any:
    """Parsed YAML of ``path``; a missing file or bad syntax is an ``InputError``."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such file")
    try:
        return yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" line {mark.line + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", exc)
        raise InputError(f"{path}:{where} not valid YAML ({problem})") from None


def load_model(model: type[T], path: str | Path) -> T:
    """Read and validate a YAML file; errors name the file and the field."""
    data = read_yaml(path)
    if not isinstance(data, dict):
        raise InputError(f"{path}: expected a mapping at the top level, got {type(data).__name__}")
    return validate(model, data, prefix=f"{path}: ")
