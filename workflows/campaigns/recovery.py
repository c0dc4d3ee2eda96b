"""Repairing a damaged campaign directory before ``resume`` computes what is missing.

- Result parts that do not verify against the manifest (truncated, a changed byte,
  another campaign's part copied in, a part written by a run that stopped before
  recording it) are moved to ``results/damaged/`` under their name and the time of
  the move: kept for inspection, never deleted. ``resume`` then recomputes them;
  each chunk is a pure function of its samples, so the repaired results are those of
  an undamaged run.
- A missing or unreadable ``manifest.json`` is rebuilt from ``config.yaml``,
  ``vehicle.yaml``, ``samples.parquet`` and the parts whose content is this
  campaign's (readable, the campaign's columns, the chunk's samples); the others are
  moved aside. Without readable inputs the directory is refused with one line
  saying what is wrong.

The caller holds the directory's lock (:func:`lvstab.storage.directory_lock`).
"""

import shutil
import time
from pathlib import Path

import numpy as np
import pandas as pd

from lvstab.errors import StorageError
from lvstab.storage import write_json
from workflows.campaigns.columns import belongs, campaign_columns
from workflows.campaigns.config import CampaignConfig
from workflows.campaigns.directory import Campaign, new_manifest, open_campaign, read_inputs
from workflows.campaigns.manifest import (
    RECORDS,
    ManifestDamaged,
    forget_parts,
    part_name,
    part_problems,
    record_part,
)
from workflows.campaigns.manifest import read as read_manifest

DAMAGED = "damaged"


def set_aside(path: Path, index: int) -> Path:
    """Move part ``index`` into ``results/damaged/`` (never over an earlier one)."""
    part = path / "results" / part_name(index)
    folder = path / "results" / DAMAGED
    folder.mkdir(exist_ok=True)
    stamp = time.strftime("%Y%m%dT%H%M%S")
    target = folder / f"{part.name}.{stamp}"
    k = 1
    while target.exists():
        target, k = folder / f"{part.name}.{stamp}.{k}", k + 1
    shutil.move(part, target)
    return target


def repair(path: str | Path) -> Campaign:
    """The campaign at ``path`` with its manifest whole and every present part verified
    (what does not verify moved aside); the missing parts are left to compute."""
    path = Path(path)
    try:
        manifest = read_manifest(path)
    except ManifestDamaged:
        manifest = rebuild_manifest(path)
    damaged = list(part_problems(path, manifest))
    for index in damaged:
        set_aside(path, index)
    forget_parts(path, damaged)
    return open_campaign(path)


def _inputs(path: Path) -> tuple[CampaignConfig, dict, pd.DataFrame]:
    problem = "the manifest cannot be rebuilt: an input is missing or unreadable"
    config, vehicle = read_inputs(path, problem)
    try:
        samples = pd.read_parquet(path / "samples.parquet")
    except (OSError, ValueError) as exc:
        raise StorageError(f"{path}: {problem} ({type(exc).__name__}: "
                           f"{str(exc).splitlines()[0]})") from None
    expected = ["sample", *config.names]
    if list(samples.columns) != expected or not np.array_equal(
            samples["sample"].to_numpy(), np.arange(len(samples))):
        raise StorageError(f"{path}: the manifest cannot be rebuilt: samples.parquet does not "
                           f"hold the columns {', '.join(expected)} with samples 0..n-1")
    return config, vehicle, samples


def rebuild_manifest(path: Path) -> dict:
    """A new manifest from the inputs, with every part whose content is this campaign's
    recorded; the others moved aside. Returns the manifest (also written)."""
    config, vehicle, samples = _inputs(path)
    manifest = new_manifest(path, config, vehicle, len(samples),
                            created=f"unknown (manifest rebuilt {time.strftime('%Y-%m-%d')})")
    manifest["status"] = "incomplete"
    write_json(path / "manifest.json", manifest)
    (path / "results").mkdir(exist_ok=True)
    (path / "results" / RECORDS).unlink(missing_ok=True)  # every record made again below
    columns = campaign_columns(config, vehicle)
    chunk = manifest["chunk"]
    for i in range(manifest["n_chunks"]):
        part = path / "results" / part_name(i)
        if not part.is_file():
            continue
        expected = samples["sample"].to_numpy()[i * chunk : (i + 1) * chunk]
        try:
            frame = pd.read_parquet(part)
            ok = belongs(frame, columns, expected)
        except Exception:
            ok = False
        if not ok:
            set_aside(path, i)
            continue
        record_part(path, i, rows=len(frame), first=int(expected[0]), last=int(expected[-1]),
                    errors=int((frame["status"] != "ok").sum()))
    return read_manifest(path)
