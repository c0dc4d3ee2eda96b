"""Strict pydantic models for the project's YAML files, with one-line errors.

Every model forbids unknown keys (naming the allowed ones), rejects NaN and infinity
and booleans where a number is expected, and :func:`load_model` turns the first
validation error into an :class:`InputError` of the form ``field.path: problem (got
value)``, the value shortened. YAML is read by :func:`parse_yaml`: safe tags only,
no aliases (a few hundred bytes of nested aliases expand to gigabytes), no
duplicate keys (the last one would silently win), at most :data:`MAX_DEPTH` levels
of nesting and :data:`MAX_BYTES` bytes of UTF-8 text.
"""

import reprlib
import types
import typing
from pathlib import Path
from typing import Any, TypeVar

import yaml
from pydantic import BaseModel, ConfigDict, ValidationError, model_validator

from lvstab.errors import InputError

T = TypeVar("T", bound=BaseModel)

MAX_DEPTH = 32  # nesting levels of a YAML document (the deepest file format needs 6)
MAX_BYTES = 4 << 20  # 4 MiB: any case, vehicle or campaign file is far smaller
_short = reprlib.Repr()  # Python 3.11: limits are attributes, not arguments
_short.maxstring = _short.maxother = _short.maxlong = 60
_short.maxlist = _short.maxdict = 6
_short.maxlevel = 2


def shorten(value: object) -> str:
    """``repr(value)`` cut to a line's worth (what error messages echo)."""
    return _short.repr(value)


class _Loader(yaml.SafeLoader):
    """``yaml.SafeLoader`` without aliases or duplicate keys, with a depth limit."""

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise yaml.composer.ComposerError(
                None, None, "aliases are not allowed (a YAML alias bomb is refused)",
                event.start_mark)
        self._depth = getattr(self, "_depth", 0) + 1
        try:
            if self._depth > MAX_DEPTH:
                raise yaml.composer.ComposerError(
                    None, None, f"nesting deeper than {MAX_DEPTH} levels", self.peek_event()
                    .start_mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            if isinstance(key, typing.Hashable) and key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {shorten(key)}", key_node.start_mark)
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


class _Dumper(yaml.SafeDumper):
    """Writes shared objects out in full: no anchors, so :func:`parse_yaml` reads back
    everything lvstab writes."""

    def ignore_aliases(self, data: object) -> bool:
        return True


def dump_yaml(data: object) -> str:
    """``data`` as YAML text, keys in their order, without anchors or aliases."""
    return yaml.dump(data, Dumper=_Dumper, sort_keys=False)


def parse_yaml(text: str, source: str = "<text>") -> Any:
    """Parsed YAML of ``text`` (see the module's limits); errors are one-line
    :class:`InputError` naming ``source`` and the line."""
    if len(text) > MAX_BYTES:
        raise InputError(f"{source}: larger than {MAX_BYTES >> 20} MiB; not a lvstab file")
    try:
        return yaml.load(text, Loader=_Loader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" line {mark.line + 1}" if mark is not None else ""
        problem = " ".join(str(getattr(exc, "problem", None) or exc).split())[:200]
        raise InputError(f"{source}:{where} not valid YAML ({problem})") from None
    except (ValueError, OverflowError, RecursionError) as exc:  # e.g. a 5000-digit integer
        reason = " ".join(str(exc).split())[:200]
        raise InputError(f"{source}: not valid YAML ({type(exc).__name__}: {reason})") from None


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
                raise ValueError(f"unknown key {shorten(unknown[0])}; allowed: "
                                 + ", ".join(cls.model_fields))
            for key, value in data.items():  # `EI: true` is not the number 1
                if isinstance(value, bool) and not _admits_bool(cls.model_fields[key].annotation):
                    raise ValueError(f"{key}: expected a number, got {value!r}")
        return data


def _admits_bool(annotation: object) -> bool:
    if annotation is bool or annotation is Any:
        return True
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        return any(_admits_bool(a) for a in typing.get_args(annotation))
    return annotation not in (int, float)  # models, strings, literals: their own checks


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
    return f"{where}: {message} (got {shorten(error.get('input'))})"


def validate(model: type[T], data: Any, *, prefix: str = "") -> T:
    """``model.model_validate(data)`` with the first error as a one-line ``InputError``."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise InputError(prefix + _describe(exc.errors()[0])) from None


def read_yaml(path: str | Path) -> Any:
    """Parsed YAML of ``path`` (:func:`parse_yaml`); a missing, oversized, binary or
    non-UTF-8 file or bad syntax is an ``InputError``."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such file")
    if path.stat().st_size > MAX_BYTES:
        raise InputError(f"{path}: larger than {MAX_BYTES >> 20} MiB; not a lvstab file")
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError:
        raise InputError(f"{path}: not UTF-8 text (a binary file?)") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot read ({exc.strerror or exc})") from None
    return parse_yaml(text, str(path))


def load_model(model: type[T], path: str | Path) -> T:
    """Read and validate a YAML file; errors name the file and the field."""
    data = read_yaml(path)
    if not isinstance(data, dict):
        raise InputError(f"{path}: expected a mapping at the top level, got {type(data).__name__}")
    return validate(model, data, prefix=f"{path}: ")
