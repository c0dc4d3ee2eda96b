"""The old import paths the docs showed before ``workflows/`` was arranged in rooms
still work for one version: each re-exports its new home's names and says where it
went with a ``DeprecationWarning`` (attributed to the importing line)."""

import importlib
import sys

import pytest

MOVED = {"workflows.api": "workflows.campaigns.api",
         "workflows.campaign": "workflows.campaigns.lifecycle",
         "workflows.config": "workflows.campaigns.config",
         "workflows.openturns": "workflows.interfaces.openturns_adapter"}
USED = {"workflows.api": ("Evaluator", "evaluate"),  # the names docs and scripts used
        "workflows.campaign": ("create", "execute", "run", "resume", "summary"),
        "workflows.config": ("load_campaign", "CampaignConfig", "default_campaign"),
        "workflows.openturns": ("onset_function", "joint_distribution")}


@pytest.mark.parametrize("old", sorted(MOVED))
def test_an_old_path_reexports_its_new_home_and_warns(old):
    new = importlib.import_module(MOVED[old])
    sys.modules.pop(old, None)
    with pytest.warns(DeprecationWarning, match=f"{old} is deprecated: import {MOVED[old]}"
                      ) as record:
        __import__(old)  # as an import statement does (importlib's own frames skipped)
    shim = sys.modules[old]
    assert record[0].filename == __file__  # the user's import line, not the shim's
    for name in USED[old]:
        assert getattr(shim, name) is getattr(new, name), name


def flight_moved():
    from fem.flight.moved import MOVED as FLIGHT

    return FLIGHT


@pytest.mark.parametrize("old", sorted(flight_moved()))
def test_an_old_flight_path_is_its_new_module_and_warns(old):
    """``fem.flight.onset`` and every other module path of ``fem.flight`` before its
    rooms: the new module itself (its names and their identity), with a warning naming
    the new path, attributed to the importing line."""
    new = importlib.import_module(flight_moved()[old])
    sys.modules.pop(old, None)
    with pytest.warns(DeprecationWarning, match=f"{old} is deprecated: import "
                                                f"{flight_moved()[old]}") as record:
        __import__(old)
    assert record[0].filename == __file__
    assert sys.modules[old] is new
    sys.modules.pop(old, None)  # later tests import the new path only


def test_the_docs_old_example_still_runs():
    """The old examples' form, ``from fem.flight.onset import onset_mach``, gives the
    function the new path has."""
    from fem.flight.search.onset import onset_mach

    sys.modules.pop("fem.flight.onset", None)
    with pytest.warns(DeprecationWarning):
        from fem.flight.onset import onset_mach as old
    assert old is onset_mach
    sys.modules.pop("fem.flight.onset", None)
