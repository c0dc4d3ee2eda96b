"""docs/clusters.md's recipe, run as written: a dask scheduler and worker started from a
scheduler file, and a campaign computed on them through ``--scheduler-file``."""

import re
import shlex
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
import yaml

from tests.workflows.test_cli import lvstab
from tests.workflows.test_lifecycle import SECTION_11, sorted_results
from workflows.campaigns.lifecycle import create, execute

ROOT = Path(__file__).parents[2]


def recipe() -> list[list[str]]:
    """The tested block's three command lines (the trailing ``&`` dropped)."""
    page = (ROOT / "docs" / "clusters.md").read_text()
    block = re.search(r"## A scheduler and a worker started by hand.*?```bash\n(.*?)```",
                      page, flags=re.S).group(1)
    return [shlex.split(line.removesuffix("&").strip()) for line in block.splitlines() if line]


@pytest.mark.slow  # a scheduler and two workers of its own: forty seconds
def test_the_scheduler_file_recipe_runs_a_campaign(tmp_path, cluster):
    scheduler, worker, run = recipe()
    assert scheduler[:2] == ["dask", "scheduler"] and worker[:2] == ["dask", "worker"]
    assert run[:3] == ["lvstab", "campaign", "run"]
    data = yaml.safe_load(SECTION_11)
    data["design"]["samples"] = 4
    data["solver"] = {"chunk": 2, "modes": 8}  # the recipe, not the numbers: a small model
    (tmp_path / "campaign.yaml").write_text(yaml.safe_dump(data, sort_keys=False))  # its order
    dask = str(Path(sys.executable).parent / "dask")
    started = [subprocess.Popen([dask, *scheduler[1:]], cwd=tmp_path,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        file = tmp_path / "scheduler.json"
        deadline = time.monotonic() + 120
        while not file.is_file() and time.monotonic() < deadline:
            time.sleep(0.2)
        started.append(subprocess.Popen([dask, *worker[1:]], cwd=tmp_path,
                                        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        args = [a if not a.endswith((".yaml", ".json")) and a != "runs/cluster"
                else str(tmp_path / a) for a in run[1:]]
        r = lvstab(*args, "--no-progress")
        assert r.returncode == 0, r.stderr
    finally:
        for p in reversed(started):
            p.terminate()
        for p in started:
            p.wait(timeout=60)
    from distributed import Client

    from workflows.campaigns.config import CampaignConfig
    with Client(cluster) as c:
        execute(create(CampaignConfig.model_validate(data), tmp_path / "local"), c,
                        progress=False)
    pd.testing.assert_frame_equal(sorted_results(tmp_path / "runs" / "cluster"),
                                  sorted_results(tmp_path / "local"))


@pytest.mark.parametrize(("content", "message"), [
    (None, "--scheduler-file: no such file"),
    ("{not json", "not a scheduler file"),
    ('{"id": "Scheduler-1"}', "expected JSON with an 'address'"),
])
def test_a_bad_scheduler_file_is_one_line(tmp_path, content, message):
    file = tmp_path / "scheduler.json"
    if content is not None:
        file.write_text(content)
    r = lvstab("campaign", "run", "--out", str(tmp_path / "c"), "--scheduler-file", str(file))
    assert r.returncode == 2 and message in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and not (tmp_path / "c").exists()


def test_scheduler_and_scheduler_file_together_are_refused(tmp_path):
    r = lvstab("campaign", "run", "--out", str(tmp_path / "c"), "--scheduler",
               "tcp://127.0.0.1:1", "--scheduler-file", str(tmp_path / "s.json"))
    assert r.returncode == 2 and "give it or --scheduler, not both" in r.stderr
