"""The plain batch API, ``lvstab.evaluate`` (workflows.campaigns.api): the campaigns' task on
rows given by a script, with refusals that name the field."""

import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import lvstab
from fem.flight.ascent.parameters import Parameters
from fem.flight.definition.vehicle import default_vehicle
from fem.flight.search.onset import onset_mach
from lvstab.errors import InputError

ROOT = Path(__file__).parents[2]


def test_rows_of_named_parameters_are_the_onset_kernels():
    """Two rows naming two of the five parameters (the others nominal): the onsets of
    :func:`fem.flight.search.onset.onset_mach` for the same parameters (one batch either way:
    the same numbers), in the rows' order, with the gradient and the branches asked for."""
    rows = pd.DataFrame({"stiffness_scale": [0.95, 1.05], "chamber_pressure": [7.2e6, 6.9e6]})
    out = lvstab.evaluate(rows, outputs=["gradient", "branches"])
    ref = onset_mach(default_vehicle(), Parameters(stiffness_scale=rows["stiffness_scale"].values,
                                                   chamber_pressure=rows["chamber_pressure"].values),
                     gradient=True, branches=3)
    np.testing.assert_array_equal(out["onset_mach"], ref.mach)
    np.testing.assert_array_equal(out["branch_1_onset_mach"], ref.branch_mach[:, 0])
    assert list(out["stiffness_scale"]) == [0.95, 1.05]
    assert (out["normal_force_scale"] == 1.0).all() and (out["status"] == "ok").all()
    np.testing.assert_allclose(out["d_onset_d_stiffness_scale"], ref.gradient[:, 0], rtol=1e-12)
    assert "test_frequency_1" not in out  # the test article only when asked for


def test_an_array_takes_the_campaigns_inputs_in_order():
    x = np.array([[1.0, 1.0, 1.0, 1.0, 7e6]])
    out = lvstab.evaluate(x)
    assert out["onset_mach"].iloc[0] == pytest.approx(1.0525, abs=1e-3)  # docs/validation.md


@pytest.mark.parametrize(("inputs", "kwargs", "message"), [
    (pd.DataFrame({"stiffnes_scale": [1.0]}), {}, "inputs: unknown column 'stiffnes_scale'"),
    (np.ones((2, 3)), {}, "inputs: expected 5 columns"),
    (np.ones(5), {}, "inputs: expected a 2-D array"),
    (np.array([[1.0, np.nan, 1.0, 1.0, 7e6]]), {}, "inputs: expected finite numbers"),
    (np.ones((1, 5)), {"outputs": ["onset", "speed"]}, "outputs: expected some of"),
    (np.ones((1, 5)), {"outputs": ["margins"]}, "outputs: 'margins' needs a vehicle"),
])
def test_bad_input_names_the_field(inputs, kwargs, message):
    with pytest.raises(InputError, match=re.escape(message)):
        lvstab.evaluate(inputs, **kwargs)


def test_the_docs_example_runs():
    """docs/api.md's Python block, executed as written."""
    page = (ROOT / "docs" / "api.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", page, flags=re.S)
    assert blocks
    scope: dict = {}
    exec(blocks[0], scope)  # the page's own example
    table = scope["table"]
    # the page quotes the printed onsets to 1e-6 Mach (the kernel locates them to 1e-3
    # and the secant step smooths them far below that; across CPUs round-off of 1e-12)
    quoted = [float(v) for v in re.findall(r"\n +[0-9.]+ +[0-9.]+ +([0-9.]+) +flutter", page)]
    np.testing.assert_allclose(table["onset_mach"], quoted, atol=1e-6)
