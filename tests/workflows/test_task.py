"""The settings a campaign's task carries (workflows.campaigns.task): the campaign file's
``solver`` block and the rest of what a chunk needs, plain data that survives the trip
to a dask worker, changed only by making a new one."""

import dataclasses
import pickle

import pytest

from workflows.campaigns.config import default_campaign
from workflows.campaigns.task import TaskSettings


def test_the_settings_are_the_campaign_files_solver_block_and_the_rest():
    config = default_campaign()
    settings, mach = config.task_settings()
    block = config.solver.model_dump()
    assert {k: getattr(settings, k) for k in block} == block
    assert settings.model is None and settings.test_article is not None
    assert settings.variants is None and not settings.beyond and settings.margins
    assert mach == config.mach.model_dump()


def test_a_change_is_a_new_settings_object_and_survives_pickling():
    settings = TaskSettings()
    changed = settings.but(gradients=True, beyond=True)
    assert (changed.gradients, changed.beyond) == (True, True)
    assert (settings.gradients, settings.beyond) == (False, False)
    with pytest.raises(dataclasses.FrozenInstanceError):
        settings.modes = 8
    assert pickle.loads(pickle.dumps(changed)) == changed
    with pytest.raises(TypeError):
        settings.but(sovler="full")  # a misspelt setting is an error, not ignored
