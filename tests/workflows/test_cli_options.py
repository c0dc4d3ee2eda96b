"""The command line's shared parsers and the names it mirrors from the library."""

import pytest

from fem.flight.ascent.parameters import NAMES
from fem.flight.definition.model_form import PRESET_NAMES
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


@pytest.mark.parametrize("args", [
    ["sweep", "--points", "0"], ["sweep", "--points", "100000000"],
    ["thrust-sweep", "--speed", "1", "--points", "1"],
    ["surrogate", "sobol", "DIR", "--samples", "1000000000"],
    ["surrogate", "reliability", "DIR", "--samples", "10000000000"],
    ["report", "DIR", "--verify", "0"], ["campaign", "run", "--out", "X", "--samples", "0"],
    ["campaign", "run", "--out", "X", "--samples", "1000000000"],
    ["reliability", "--method", "is", "--budget", "10000000"],
    ["eig", "CASE", "--reduced", "100000"],
])
def test_sizes_are_bounded_with_one_line(args):
    """Issue 16, point 4: sizes that would allocate tens of GB are refused by the
    parser, before anything is read or computed."""
    from tests.workflows.test_cli import lvstab
    r = lvstab(*args)
    assert r.returncode == 2 and "expected an integer from" in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_control_characters_never_reach_the_terminal_raw(tmp_path):
    """Issue 16: a vehicle name with terminal escape sequences, and a path with a
    newline in an error, are printed escaped (the error stays one line)."""
    from tests.workflows.test_cli import lvstab
    from workflows.cli.options import printable

    assert printable("a\x1b[2Jb\x07\r") == "a\\x1b[2Jb\\x07\\r"
    assert printable("x\ny", lines=False) == "x\\ny" and printable("x\ny") == "x\ny"
    from fem.flight.definition.spec import default_vehicle_spec
    from lvstab.schema import dump_yaml
    spec = default_vehicle_spec().model_dump(mode="json")
    spec["name"] = "evil\x1b]0;owned\x07\x1b[2J"
    vehicle = tmp_path / "v.yaml"
    vehicle.write_text(dump_yaml(spec))
    r = lvstab("vehicle", "show", "--vehicle", str(vehicle))
    assert r.returncode == 0, r.stderr
    assert "\x1b" not in r.stdout and "\x07" not in r.stdout and "evil\\x1b]0;owned" in r.stdout
    bad = lvstab("eig", str(tmp_path / "no\nsuch\x1b[2J.yaml"))
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1
    assert "\x1b" not in bad.stderr


def test_version_prints_the_release():
    """``lvstab --version``: the release of pyproject.toml (the installed metadata's),
    exit 0; no subcommand is needed."""
    import tomllib
    from pathlib import Path

    from tests.workflows.test_cli import lvstab

    release = tomllib.loads((Path(__file__).parents[2] / "pyproject.toml").read_text())[
        "project"]["version"]
    out = lvstab("--version")
    assert out.returncode == 0 and out.stdout.strip() == f"lvstab {release}"
