"""Monte Carlo campaigns: a directory of inputs and results, executed on dask.

Layout of a campaign directory::

    config.yaml        the normalised campaign config
    vehicle.yaml       the vehicle it runs on (a copy: the campaign does not depend
                       on files elsewhere)
    manifest.json      hashes, seed, package versions, counts, status
    samples.parquet    every sample's parameter values, drawn before any dispatch
    results/part-NNNNN.parquet   one file per chunk of samples, written atomically

All samples are drawn up front and chunked by index, and each chunk is a pure
function of its samples, so the results do not depend on the number of workers, on
scheduling or on interruptions; ``resume`` computes only the chunks whose part is
missing, and refuses a directory whose config, vehicle or samples changed.
"""

import hashlib
import json
import os
import platform
import shutil
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from fem.flight.spec import VehicleSpec, default_vehicle_spec, load_vehicle_spec
from lvstab.errors import InputError, StorageError
from lvstab.storage import atomic_path, write_json
from uq.distributions import transform
from uq.estimators import convergence, summarise
from uq.sampling import unit_design
from workflows.config import CampaignConfig
from workflows.evaluate import RESULT_COLUMNS, evaluate_chunk

FORMAT = 2  # 2: results carry at_start; the onset search of the model-form release
PACKAGES = ("lvstab", "torch", "numpy", "scipy", "pandas", "pyarrow", "dask", "distributed")


def _versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def _file_digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def draw_samples(config: CampaignConfig) -> pd.DataFrame:
    """The campaign's samples: column ``sample`` and one per uncertain parameter."""
    d = config.design
    u = unit_design(d.method, d.samples, len(config.names), seed=d.seed)
    x = transform(u, list(config.parameters.values()), config.correlation_matrix())
    frame = pd.DataFrame(x, columns=config.names)
    frame.insert(0, "sample", np.arange(d.samples, dtype=np.int64))
    return frame


def resolve_vehicle(config: CampaignConfig, base: Path | None) -> dict:
    """The vehicle spec (as a plain dict) that a campaign runs on."""
    if config.vehicle == "default":
        return default_vehicle_spec().model_dump(mode="json")
    path = Path(config.vehicle)
    if not path.is_absolute() and base is not None:
        path = base / path
    return load_vehicle_spec(path).model_dump(mode="json")


@dataclass(frozen=True)
class Campaign:
    """An opened campaign directory."""

    path: Path
    config: CampaignConfig
    vehicle: dict
    manifest: dict
    samples: pd.DataFrame

    @property
    def results_dir(self) -> Path:
        return self.path / "results"

    @property
    def chunk(self) -> int:
        return int(self.manifest["chunk"])

    def chunk_rows(self, index: int) -> slice:
        return slice(index * self.chunk, min(len(self.samples), (index + 1) * self.chunk))

    def part_path(self, index: int) -> Path:
        return self.results_dir / f"part-{index:05d}.parquet"

    def missing(self) -> list[int]:
        return [i for i in range(self.manifest["n_chunks"]) if not self.part_path(i).is_file()]

    def results(self) -> pd.DataFrame:
        """All stored result rows, checked: each sample at most once, in its own chunk."""
        frames = []
        for i in range(self.manifest["n_chunks"]):
            part = self.part_path(i)
            if not part.is_file():
                continue
            frame = pd.read_parquet(part)
            expected = self.samples["sample"].to_numpy()[self.chunk_rows(i)]
            if not np.array_equal(frame["sample"].to_numpy(), expected):
                raise StorageError(f"{part}: holds samples that are not those of chunk {i}; "
                                   "the directory is damaged or mixed with another campaign")
            frames.append(frame)
        if not frames:
            return pd.DataFrame(columns=list(RESULT_COLUMNS))
        return pd.concat(frames, ignore_index=True)


def create(config: CampaignConfig, out: str | Path, *, base: Path | None = None,
           samples: pd.DataFrame | None = None, vehicle: dict | None = None) -> Campaign:
    """Write a new campaign directory (atomically: all of it or nothing).

    ``samples`` (columns ``config.names``) replaces the designed draw, as active
    learning does; ``vehicle`` (a spec dict) replaces the config's vehicle. Refuses an
    existing directory that is not empty.
    """
    out = Path(out)
    vehicle = resolve_vehicle(config, base) if vehicle is None else vehicle
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        hint = ("; to continue it: lvstab campaign resume " + str(out)
                if (out / "manifest.json").is_file() else "")
        raise StorageError(f"{out}: exists and is not empty{hint}")
    if samples is None:
        samples = draw_samples(config)
    else:
        samples = samples[config.names].reset_index(drop=True)
        samples.insert(0, "sample", np.arange(len(samples), dtype=np.int64))
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        (staging / "config.yaml").write_text(yaml.safe_dump(config.normalised(), sort_keys=False))
        (staging / "vehicle.yaml").write_text(yaml.safe_dump(vehicle, sort_keys=False))
        samples.to_parquet(staging / "samples.parquet", index=False)
        (staging / "results").mkdir()
        n = len(samples)
        manifest = {
            "format": FORMAT,
            "config_hash": config.digest(vehicle),
            "samples_hash": _file_digest(staging / "samples.parquet"),
            "seed": config.design.seed, "design": config.design.method,
            "n_samples": n, "chunk": config.solver.chunk,
            "n_chunks": -(-n // config.solver.chunk), "parameters": config.names,
            "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "versions": _versions(),
            "status": "created", "completed_chunks": 0, "failed_samples": 0,
        }
        write_json(staging / "manifest.json", manifest)
        os.chmod(staging, 0o777 & ~_umask())
        if out.exists():
            out.rmdir()
        os.rename(staging, out)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return open_campaign(out)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def open_campaign(path: str | Path) -> Campaign:
    """Open and check a campaign directory: complete, and unchanged since creation."""
    path = Path(path)
    manifest_path = path / "manifest.json"
    if not manifest_path.is_file():
        raise StorageError(f"{path}: not a campaign directory (no manifest.json)")
    try:
        manifest = json.loads(manifest_path.read_text())
        config = CampaignConfig.model_validate(yaml.safe_load((path / "config.yaml").read_text()))
        vehicle = yaml.safe_load((path / "vehicle.yaml").read_text())
        VehicleSpec.model_validate(vehicle)
    except (OSError, ValueError, yaml.YAMLError) as exc:
        raise StorageError(f"{path}: damaged campaign directory ({type(exc).__name__}: "
                           f"{str(exc).splitlines()[0]})") from None
    if manifest.get("format") != FORMAT:
        raise StorageError(f"{path}: campaign format {manifest.get('format')!r}, expected "
                           f"{FORMAT} (made by another lvstab version; run the campaign "
                           "again in a new directory)")
    if config.digest(vehicle) != manifest["config_hash"]:
        raise StorageError(f"{path}: config.yaml or vehicle.yaml changed since the campaign "
                           "was created; start a new campaign in another directory")
    samples_path = path / "samples.parquet"
    if not samples_path.is_file() or _file_digest(samples_path) != manifest["samples_hash"]:
        raise StorageError(f"{path}: samples.parquet is missing or changed since the campaign "
                           "was created")
    return Campaign(path, config, vehicle, manifest, pd.read_parquet(samples_path))


def _update_manifest(campaign: Campaign, **changes) -> None:
    manifest = json.loads((campaign.path / "manifest.json").read_text())
    manifest.update(changes, updated=time.strftime("%Y-%m-%dT%H:%M:%S%z"))
    write_json(campaign.path / "manifest.json", manifest)


def execute(campaign: Campaign, client, *, progress: bool = True,
            on_chunk: Callable[[int], None] | None = None) -> Campaign:
    """Compute the missing chunks on ``client``'s cluster, writing each part as it lands."""
    from distributed import as_completed
    from tqdm import tqdm

    todo = campaign.missing()
    config = campaign.config
    solver, mach = config.solver.model_dump(), config.mach.model_dump()
    solver["model"] = None if config.model is None else config.model.model_dump()
    done_samples = len(campaign.samples) - sum(
        campaign.chunk_rows(i).stop - campaign.chunk_rows(i).start for i in todo)
    _update_manifest(campaign, status="running")
    if todo:
        from workflows.cluster import warm_up
        warm_up(client)
    vehicle = client.scatter(campaign.vehicle, broadcast=True) if todo else None
    futures = {}
    for i in todo:
        chunk = campaign.samples.iloc[campaign.chunk_rows(i)].reset_index(drop=True)
        futures[client.submit(evaluate_chunk, vehicle, solver, mach, chunk, pure=False,
                              key=f"chunk-{campaign.manifest['config_hash'][:12]}-{i}")] = i
    bar = tqdm(total=len(campaign.samples), initial=done_samples, unit="sample",
               desc="campaign", disable=not progress, smoothing=0.1)
    try:
        for future, frame in as_completed(futures, with_results=True):
            i = futures[future]
            with atomic_path(campaign.part_path(i)) as tmp:
                frame.to_parquet(tmp, index=False)
            bar.update(len(frame))
            if on_chunk is not None:
                on_chunk(i)
    finally:
        bar.close()
    results = campaign.results()
    complete = not campaign.missing()
    _update_manifest(campaign, status="complete" if complete else "incomplete",
                     completed_chunks=campaign.manifest["n_chunks"] - len(campaign.missing()),
                     failed_samples=int((results["status"] != "ok").sum()))
    return open_campaign(campaign.path)


def run(config: CampaignConfig, out: str | Path, *, base: Path | None = None, workers: int = 2,
        scheduler: str | None = None, dashboard: bool = False, progress: bool = True
        ) -> Campaign:
    """Create a campaign directory and compute it on a dask cluster."""
    from workflows.cluster import dask_client

    campaign = create(config, out, base=base)
    with dask_client(workers=workers, scheduler=scheduler, dashboard=dashboard) as client:
        return execute(campaign, client, progress=progress)


def resume(path: str | Path, *, workers: int = 2, scheduler: str | None = None,
           dashboard: bool = False, progress: bool = True) -> Campaign:
    """Compute what an interrupted campaign is missing."""
    from workflows.cluster import dask_client

    campaign = open_campaign(path)
    if not campaign.missing():
        return campaign
    with dask_client(workers=workers, scheduler=scheduler, dashboard=dashboard) as client:
        return execute(campaign, client, progress=progress)


def status(path: str | Path) -> dict:
    campaign = open_campaign(path)
    results = campaign.results()
    m = campaign.manifest
    missing = campaign.missing()
    return {"path": str(campaign.path), "status": "complete" if not missing else
            ("not started" if len(missing) == m["n_chunks"] else "incomplete"),
            "samples": m["n_samples"], "computed": len(results),
            "failed": int((results["status"] != "ok").sum()),
            "chunks": m["n_chunks"], "chunks_missing": len(missing),
            "config_hash": m["config_hash"], "created": m["created"],
            "seed": m["seed"], "design": m["design"], "versions": m["versions"]}


def summary(path: str | Path, *, seed: int = 0) -> dict:
    """Failure probability, onset statistics and their convergence, as a dict."""
    campaign = open_campaign(path)
    results = campaign.results().sort_values("sample")
    if results.empty:
        raise InputError(f"{path}: no results yet; run or resume the campaign first")
    ok = results["status"].eq("ok").to_numpy()
    s = summarise(results["onset_mach"].to_numpy(), results["onset_type"].to_numpy(),
                  results["censored"].to_numpy(), ok, campaign.config.m_req,
                  at_start=results["at_start"].to_numpy(), seed=seed)
    out = s.as_dict()
    out["convergence"] = convergence(results["onset_mach"].to_numpy(),
                                     results["censored"].to_numpy(), ok, campaign.config.m_req)
    out["complete"] = not campaign.missing()
    out["samples"] = campaign.manifest["n_samples"]
    return out
