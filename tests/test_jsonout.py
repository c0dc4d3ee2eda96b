"""Strict JSON (lvstab.jsonout): what Python's ``json`` would write as ``NaN`` or stop
on is a plain value or ``null``, and the strict parser refuses non-finite constants."""

import numpy as np
import pytest

from lvstab.jsonout import dumps, loads_strict, plain


def test_the_strict_writer_and_parser():
    """NaN and infinities become null, NumPy values plain numbers and lists; a value
    with no JSON form is null and named; the strict parser refuses what Python's
    ``json`` would write."""
    text, dropped = dumps({"a": np.float64("nan"), "b": [np.inf, -np.inf, np.int64(3)],
                           "c": np.array([[1.0, np.nan]]), "d": np.bool_(True),
                           "e": object(), "f": (np.float32(0.5),)})
    assert loads_strict(text) == {"a": None, "b": [None, None, 3], "c": [[1.0, None]],
                                  "d": True, "e": None, "f": [0.5]}
    assert dropped == ["e (object)"]
    for bad in ("NaN", "[Infinity]", '{"x": -Infinity}'):
        with pytest.raises(ValueError, match="non-finite"):
            loads_strict(bad)
    assert plain({"k": [1, "x", None, False]}) == {"k": [1, "x", None, False]}


def test_a_value_dropped_inside_a_list_is_named_by_its_index():
    """The place of a value with no JSON form is its path of keys and list indices, at
    any depth, and ``(top)`` for the value itself."""
    dropped: list[str] = []
    out = plain({"runs": [1.0, {"x": object()}, [2, {1j}]], "top": [object()]}, dropped)
    assert out == {"runs": [1.0, {"x": None}, [2, [None]]], "top": [None]}
    assert dropped == ["runs.1.x (object)", "runs.2.1.0 (complex)", "top.0 (object)"]
    dropped = []
    assert plain([object(), [b"raw"]], dropped) == [None, [None]]
    assert dropped == ["0 (object)", "1.0 (bytes)"]
    dropped = []
    assert plain(object(), dropped) is None and dropped == ["(top) (object)"]
