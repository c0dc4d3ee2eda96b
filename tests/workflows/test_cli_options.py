"""The command line's shared parsers and the names it mirrors from the library."""

import pytest

from fem.flight.model_form import PRESET_NAMES
from fem.flight.parameters import NAMES
from lvstab.errors import InputError
from workflows.cli.options import PARAMETER_NAMES, PRESETS, parse_range, parse_set


def test_set_parses_known_names_only():
    assert parse_set(["stiffness_scale=1.1", "chamber_pressure=6.5e6"], NAMES) == {
        "stiffness_scale": 1.1, "chamber_pressure": 6.5e6}
    with pytest.raises(InputError, match="--set: expected NAME=VALUE with NAME one of"):
        parse_set(["stifness_scale=1.1"], NAMES)
    with pytest.raises(InputError, match="--set friction_scale: expected a finite number > 0"):
        parse_set(["friction_scale=-1"], NAMES)
    with pytest.raises(InputError, match="--set a: expected a number, got 'x'"):
        parse_set(["a=x"], ["a"])
    assert parse_set(["a=-1"], ["a"], positive=False) == {"a": -1.0}


def test_ranges():
    assert parse_range("0.05:2.8") == (0.05, 2.8)
    for bad in ("2:1", "1:1", "a:b", "1", "1:nan"):
        with pytest.raises(InputError, match="expected A:B with numbers A < B"):
            parse_range(bad)


def test_the_names_the_command_line_mirrors_are_the_library_s():
    """Mirrored so that --help imports no numerics; they must not drift."""
    assert PARAMETER_NAMES == NAMES and PRESETS == PRESET_NAMES
