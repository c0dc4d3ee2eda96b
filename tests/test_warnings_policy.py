"""The suite's early warning (pyproject.toml, ``filterwarnings``): a deprecation that
lvstab's own code triggers in a dependency fails the suite, one a dependency raises
about its own internals does not (it would fail the suite for what lvstab cannot
change)."""

import re
import warnings

import pytest

OURS = ("fem.flight.search.onset", "uq.rare_events", "surrogates.training", "workflows.cli",
        "lvstab.storage", "tests.uq.test_rare_events")
THEIRS = ("pandas.core.frame", "dask.array.core", "openturns.analytical", "fem_tools",
          "uqtestfuns.core", "workflowsx")
CATEGORIES = (DeprecationWarning, PendingDeprecationWarning, FutureWarning)


def action(category: type[Warning], module: str) -> str:
    """What the warnings filters in force do with ``category`` attributed to
    ``module``: the first filter that matches decides (as ``warnings.warn`` does)."""
    for act, message, cat, mod, lineno in warnings.filters:
        if ((message is None or message.match("a deprecated call")) and
                issubclass(category, cat) and (mod is None or mod.match(module)) and
                lineno == 0):
            return act
    return "default"


@pytest.mark.parametrize("category", CATEGORIES)
def test_a_deprecation_attributed_to_lvstab_is_an_error(category):
    for module in OURS:
        assert action(category, module) == "error", module
        with pytest.raises(category, match="a deprecated call"):
            warnings.warn_explicit("a deprecated call", category, f"{module}.py", 1,
                                   module=module)


@pytest.mark.parametrize("category", CATEGORIES)
def test_a_dependency_warning_about_its_own_internals_is_not(category):
    for module in THEIRS:
        assert action(category, module) != "error", module


def test_the_filters_are_the_ones_pyproject_declares():
    """The filters come from pyproject.toml (not from a conftest that could drift), one
    per category, each with the same module pattern."""
    import tomllib
    from pathlib import Path

    ini = tomllib.loads((Path(__file__).parents[1] / "pyproject.toml").read_text())
    lines = ini["tool"]["pytest"]["ini_options"]["filterwarnings"]
    parsed = [line.split(":", 3) for line in lines]
    assert {p[2] for p in parsed} == {c.__name__ for c in CATEGORIES}
    assert {p[0] for p in parsed} == {"error"}
    patterns = {p[3] for p in parsed}
    assert len(patterns) == 1
    pattern = re.compile(patterns.pop())
    assert all(pattern.match(m) for m in OURS) and not any(pattern.match(m) for m in THEIRS)
