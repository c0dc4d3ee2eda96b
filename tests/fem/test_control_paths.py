"""The control block's numbers as vehicle paths (fem.flight.definition.control_paths): the defaults
a file leaves out resolved where the loop puts them, the file's own value apart from a
default, and a value written back where its path says."""

import math

import pytest

from fem.flight.definition.control_paths import (
    control_numbers,
    control_paths,
    spec_value,
    write_value,
)
from fem.flight.definition.spec import load_vehicle_spec


@pytest.fixture(scope="module")
def spec():
    return load_vehicle_spec("default-controlled")


def test_the_defaults_are_resolved_where_the_loop_puts_them(spec):
    """A gimbal left out sits at the tail, a sensor left out at a quarter of the
    length (the spec's forward instrument bay); every value is a float by its path."""
    numbers = control_numbers(spec)
    length = sum(s.length for s in spec.segments)
    c = spec.control
    expected_gimbal = length if c.gimbal_station is None else c.gimbal_station
    assert numbers["control/gimbal_station"] == pytest.approx(expected_gimbal)
    if c.attitude_sensor is None:
        assert numbers["control/attitude_sensor"] == pytest.approx(0.25 * length)
    assert numbers["control/actuator/omega"] == c.actuator.omega
    assert all(isinstance(v, float) for v in numbers.values())
    assert control_paths(spec) == list(numbers)
    assert all(p.startswith("control/") for p in numbers)


def test_the_files_own_value_and_a_default_are_told_apart(spec):
    assert spec_value(spec, "control/actuator/omega") == spec.control.actuator.omega
    if spec.control.gimbal_station is None:
        assert spec_value(spec, "control/gimbal_station") is None
    assert not math.isnan(control_numbers(spec)["control/gimbal_station"])


def test_a_value_written_back_lands_at_its_path(spec):
    data = spec.model_dump(mode="json")
    write_value(data, "control/actuator/omega", 77.0)
    assert data["control"]["actuator"]["omega"] == 77.0
    again = type(spec).model_validate(data)
    assert spec_value(again, "control/actuator/omega") == 77.0
    assert control_numbers(again)["control/actuator/omega"] == 77.0
