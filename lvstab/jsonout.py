"""JSON that every parser reads: no ``NaN`` or ``Infinity``, no value lost to a type.

Python's ``json`` writes ``NaN`` and ``Infinity``, which strict parsers (JavaScript's
``JSON.parse``, ``jq``, Go, Rust's serde) refuse, and stops with a ``TypeError`` at
the first NumPy array. :func:`plain` turns a result into JSON's own types first:
NumPy scalars and arrays become numbers and lists, a non-finite float becomes
``null`` (an undefined number: a mean over no runs, an onset that was never found),
dates and paths become strings; a value of any other type becomes ``null`` and its
place is reported, so a result that cannot be written whole is written as far as it
can be and says what is missing, rather than being lost after the work that made it.
"""

import datetime
import json
import math
from collections.abc import Mapping
from pathlib import PurePath

import numpy as np


def plain(value: object, dropped: list[str] | None = None, where: str = "") -> object:
    """``value`` in JSON's own types (dict, list, str, int, finite float, bool, None).

    ``dropped``, when given, collects the places (``key.0.name``) of values that have
    no JSON form and were written as ``null``.
    """
    if value is None or isinstance(value, bool | str):
        return value
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.ndarray):
        return plain(value.tolist(), dropped, where)
    if isinstance(value, Mapping):
        return {str(k): plain(v, dropped, f"{where}.{k}" if where else str(k))
                for k, v in value.items()}
    if isinstance(value, list | tuple | set | frozenset):
        return [plain(v, dropped, f"{where}.{i}" if where else str(i))
                for i, v in enumerate(value)]
    if isinstance(value, datetime.date | datetime.datetime):
        return value.isoformat()
    if isinstance(value, PurePath):
        return str(value)
    if hasattr(value, "isoformat"):  # pandas' Timestamp
        return value.isoformat()
    if dropped is not None:
        dropped.append(f"{where or '(top)'} ({type(value).__name__})")
    return None


def dumps(data: object, *, indent: int | None = 2) -> tuple[str, list[str]]:
    """Strict JSON text of ``data`` and the places of values written as ``null``
    because they have no JSON form (see :func:`plain`)."""
    dropped: list[str] = []
    text = json.dumps(plain(data, dropped), indent=indent, allow_nan=False)
    return text, dropped


def loads_strict(text: str) -> object:
    """``json.loads`` that refuses ``NaN``, ``Infinity`` and ``-Infinity`` (as strict
    parsers do), so that a test of the output is a test for every parser."""
    def refuse(name: str) -> None:
        raise ValueError(f"non-finite JSON constant {name}")
    return json.loads(text, parse_constant=refuse)
