"""Reading the project's YAML files safely (issue 16, points 3, 5, 6): no alias bombs,
no duplicate keys, bounded depth and size, UTF-8 text only, booleans are not numbers,
and error messages that echo a bounded part of the input; each a one-line error and
exit code 2 from the command line."""

import time

import pytest

from lvstab.errors import InputError
from lvstab.schema import MAX_DEPTH, dump_yaml, parse_yaml, read_yaml
from tests.workflows.test_cli import SECTION_9, lvstab

BOMB = "\n".join(["a: &a [x, x, x, x, x, x, x, x, x]"]
                 + [f"{chr(98 + i)}: &{chr(98 + i)} [*{chr(97 + i)}, *{chr(97 + i)}, "
                    f"*{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}, "
                    f"*{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}]" for i in range(9)])


def test_an_alias_bomb_is_refused_at_once():
    start = time.perf_counter()
    with pytest.raises(InputError, match="aliases are not allowed"):
        parse_yaml(BOMB, "bomb.yaml")
    assert time.perf_counter() - start < 1  # refused before anything is expanded


def test_duplicate_keys_are_refused_with_the_key_and_line():
    with pytest.raises(InputError,
                       match=r"c.yaml: line 3 not valid YAML \(duplicate key 'design'\)"):
        parse_yaml("design: {samples: 4}\nm_req: 0.9\ndesign: {samples: 8}\n", "c.yaml")


def test_nesting_is_bounded():
    deep = "a: " + "[" * (MAX_DEPTH + 5) + "]" * (MAX_DEPTH + 5)
    with pytest.raises(InputError, match="nesting deeper than"):
        parse_yaml(deep)
    with pytest.raises(InputError, match="nesting deeper than"):
        parse_yaml("[" * 10_000 + "]" * 10_000)  # no RecursionError


def test_what_lvstab_writes_it_reads_back():
    shared = [1.0, 2.0]
    data = {"a": shared, "b": shared}  # one object twice: SafeDumper would write an alias
    assert parse_yaml(dump_yaml(data)) == data


def test_binary_and_non_utf8_files(tmp_path):
    binary = tmp_path / "b.yaml"
    binary.write_bytes(bytes(range(256)))
    with pytest.raises(InputError, match="not UTF-8 text"):
        read_yaml(binary)


@pytest.mark.parametrize(("change", "message"), [
    (("EI: 1.0", "EI: true"), "EI: expected a number, got True"),
    (("EI: 1.0", "EI: " + "9" * 5000), "not valid YAML (ValueError"),
    (("EI: 1.0", "EI: 1.0, EI: 2.0"), "duplicate key 'EI'"),
])
def test_case_file_errors_are_one_bounded_line(change, message, tmp_path):
    case = tmp_path / "case.yaml"
    case.write_text(SECTION_9.replace(*change))
    r = lvstab("eig", str(case))
    assert r.returncode == 2 and message in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and len(lines[0]) < 400, r.stderr[:500]


def test_command_line_refuses_an_alias_bomb_in_one_line(tmp_path):
    bomb = tmp_path / "bomb.yaml"
    bomb.write_text(BOMB)
    for command in (["eig", str(bomb)], ["campaign", "run", str(bomb), "--out",
                                         str(tmp_path / "c")], ["vehicle", "show",
                                                                "--vehicle", str(bomb)]):
        r = lvstab(*command)
        assert r.returncode == 2 and "aliases are not allowed" in r.stderr, command
        assert len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "c").exists()


def test_duplicate_segment_names_are_refused():
    from fem.flight.definition.spec import VehicleSpec, default_vehicle_spec
    from lvstab.schema import validate

    spec = default_vehicle_spec().model_dump(mode="json")
    spec["segments"][1]["name"] = spec["segments"][0]["name"]
    with pytest.raises(InputError, match="segments: names must be unique"):
        validate(VehicleSpec, spec)


def test_a_lognormal_with_an_absurd_spread_is_one_line(tmp_path):
    """Issue 16: `std: 1e300` overflowed into a traceback."""
    from tests.workflows.test_lifecycle import SECTION_11
    config = tmp_path / "c.yaml"
    config.write_text(SECTION_11.replace("std: 2.45e5", "std: 1.0e+300"))
    r = lvstab("campaign", "run", str(config), "--out", str(tmp_path / "c"))
    assert r.returncode == 2 and "std: expected at most 1000 times the mean" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and not (tmp_path / "c").exists()


def test_a_name_near_the_file_system_limit_is_written_atomically(tmp_path):
    """Issue 16: a 250-character name failed (the temporary name beside it was longer)."""
    from lvstab.storage import write_json
    target = tmp_path / ("r" * 245 + ".json")
    write_json(target, {"a": 1})
    assert target.read_text().strip().startswith("{") and len(list(tmp_path.iterdir())) == 1
