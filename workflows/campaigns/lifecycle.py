"""Monte Carlo campaigns: a directory of inputs and results (:mod:`workflows.campaigns.directory`),
executed on dask.

All samples are drawn up front and chunked by index, and each chunk is a pure
function of its samples, so the results do not depend on the number of workers, on
scheduling or on interruptions; ``resume`` computes only the chunks whose part is
missing, and refuses a directory whose config, vehicle or samples changed.
"""

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from lvstab.errors import InputError, LvstabError, StorageError
from lvstab.schema import dump_yaml
from lvstab.storage import (
    atomic_directory,
    atomic_path,
    directory_lock,
    file_digest,
    write_json,
)
from uq.estimators import Summary, convergence, event_probabilities, failures, summarise
from workflows.campaigns.columns import controlled, requirement_events
from workflows.campaigns.config import CampaignConfig
from workflows.campaigns.directory import Campaign, new_manifest, open_campaign, resolve_vehicle
from workflows.campaigns.manifest import CampaignStatus, record_part
from workflows.campaigns.manifest import status as campaign_status
from workflows.campaigns.manifest import update as update_manifest
from workflows.campaigns.recovery import repair

WINDOW_PER_WORKER = 4  # chunks in flight per worker (enough to keep each one busy)


def draw_samples(config: CampaignConfig, base: Path | None = None) -> pd.DataFrame:
    """The campaign's samples: column ``sample`` and one per uncertain parameter
    (``posterior``: :func:`posterior_samples`, its file relative to ``base``)."""
    d = config.design
    if d.method == "posterior":
        x = posterior_samples(config, base)
    else:
        x = config.space.sample(d.samples, method=d.method, seed=d.seed)
    frame = pd.DataFrame(x, columns=config.names)
    frame.insert(0, "sample", np.arange(d.samples, dtype=np.int64))
    return frame


def posterior_path(config: CampaignConfig, base: Path | None) -> Path:
    """A ``posterior`` design's file, relative to the campaign file's folder ``base``."""
    path = Path(config.design.path)
    return path if path.is_absolute() or base is None else base / path


def posterior_samples(config: CampaignConfig, base: Path | None) -> np.ndarray:
    """``design.samples`` draws (`n x d`) of a calibration's posterior: rows of its
    ``posterior.parquet`` picked at random (seeded; with replacement only if it has fewer
    rows), the other inputs drawn from their prior given them (the copula's
    conditional, :meth:`uq.space.InputSpace.conditional_sample`). The file must hold
    the campaign's stiffness inputs and only inputs of the campaign."""
    from workflows.campaigns.config import stiffness_inputs

    d = config.design
    path = posterior_path(config, base)
    try:
        posterior = pd.read_parquet(path)
    except (OSError, ValueError) as exc:
        raise InputError(f"design.path: expected a calibration's posterior.parquet, got "
                         f"{str(path)!r} ({type(exc).__name__})") from None
    names = stiffness_inputs(config)
    missing = [n for n in names if n not in posterior]
    if not names or missing:
        raise InputError(f"design.path: the posterior must hold the campaign's stiffness "
                         f"inputs {names}, missing {missing}")
    rng = np.random.default_rng(d.seed)
    rows = rng.choice(len(posterior), size=d.samples, replace=d.samples > len(posterior))
    known = {n: posterior[n].to_numpy(dtype=float)[rows] for n in names}
    return config.space.conditional_sample(known, rng)


def create(config: CampaignConfig, out: str | Path, *, base: Path | None = None,
           samples: pd.DataFrame | None = None, vehicle: dict | None = None) -> Campaign:
    """Write a new campaign directory (atomically: all of it or nothing).

    ``samples`` (columns ``config.names``) replaces the designed draw, as active
    learning does; ``vehicle`` (a spec dict) replaces the config's vehicle. Refuses an
    existing directory that is not empty.
    """
    out = Path(out)
    vehicle = resolve_vehicle(config, base) if vehicle is None else vehicle
    config = config.bound(vehicle)  # paths checked, field terms fixed: before any write
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        hint = ("; to continue it: lvstab campaign resume " + str(out)
                if (out / "manifest.json").is_file() else "")
        raise StorageError(f"{out}: exists and is not empty{hint}")
    if samples is None:
        samples = draw_samples(config, base)
    else:
        samples = samples[config.names].reset_index(drop=True)
        samples.insert(0, "sample", np.arange(len(samples), dtype=np.int64))
    with atomic_directory(out) as staging:
        (staging / "config.yaml").write_text(dump_yaml(config.normalised()))
        (staging / "vehicle.yaml").write_text(dump_yaml(vehicle))
        samples.to_parquet(staging / "samples.parquet", index=False)
        (staging / "results").mkdir()
        manifest = new_manifest(staging, config, vehicle, len(samples))
        if config.design.method == "posterior":  # what the samples were drawn from
            source = posterior_path(config, base)
            manifest["posterior"] = {"path": str(source.resolve()),
                                     "sha256": file_digest(source)}
        write_json(staging / "manifest.json", manifest)
    del samples  # before reading them back: one copy in memory, not two (10^7 samples)
    return open_campaign(out)


def write_part(path: Path, frame: pd.DataFrame) -> None:
    """One result part, atomically: the whole file or none."""
    with atomic_path(path) as tmp:
        frame.to_parquet(tmp, index=False)


def execute(campaign: Campaign, client, *, progress: bool = True,
            on_chunk: Callable[[int], None] | None = None) -> Campaign:
    """Compute the missing chunks on ``client``'s cluster, writing each part as it lands
    and recording it in the manifest (hash, rows, sample range, failed solves).

    Holds the directory's one-writer lock throughout (a second writer is refused
    with the holder's PID). A part that cannot be written (no space left, no
    permission) stops the run with one line naming the file; nothing partial is
    left, and ``resume`` completes the campaign later.
    """
    with directory_lock(campaign.path, "campaign"):
        return _execute(campaign, client, progress=progress, on_chunk=on_chunk)


def _execute(campaign: Campaign, client, *, progress: bool,
             on_chunk: Callable[[int], None] | None) -> Campaign:
    from distributed import as_completed
    from tqdm import tqdm

    from workflows.campaigns.evaluate import (
        evaluate_chunk,  # the kernel: PyTorch, only when computing
    )

    todo = campaign.missing()
    settings, mach = campaign.config.task_settings()
    done_samples = len(campaign.samples) - sum(
        campaign.chunk_rows(i).stop - campaign.chunk_rows(i).start for i in todo)
    update_manifest(campaign.path, status="running")
    if todo:
        from workflows.campaigns.cluster import warm_up
        warm_up(client)
    # the vehicle spec (a few kB) goes with each task: scattered data lives on workers, and
    # a worker lost mid-campaign took it along, failing the chunks that needed it
    vehicle = campaign.vehicle
    futures: dict = {}
    queue = iter(todo)

    def submit_next() -> object | None:
        i = next(queue, None)
        if i is None:
            return None
        chunk = campaign.samples.iloc[campaign.chunk_rows(i)].reset_index(drop=True)
        future = client.submit(evaluate_chunk, vehicle, settings, mach, chunk, pure=False,
                               key=f"chunk-{campaign.manifest['config_hash'][:12]}-{i}")
        futures[future] = i
        return future

    # a bounded window of tasks in flight: the submitting process holds a few chunks
    # per worker, not the whole campaign, however many samples it has
    window = WINDOW_PER_WORKER * max(1, len(client.scheduler_info().get("workers", {})))
    first = [f for f in (submit_next() for _ in range(window)) if f is not None]
    running = as_completed(first, with_results=True)
    bar = tqdm(total=len(campaign.samples), initial=done_samples, unit="sample",
               desc="campaign", disable=not progress, smoothing=0.1)
    try:
        for future, frame in running:
            i = futures.pop(future)
            if future.status != "finished":  # cancelled, or an error outside the kernel
                raise LvstabError(f"chunk {i}: {future.status} ({str(frame)[:200]}); "
                                  f"`lvstab campaign resume {campaign.path}` computes it")
            following = submit_next()
            if following is not None:
                running.add(following)
            part = campaign.part_path(i)
            try:
                write_part(part, frame)
                record_part(campaign.path, i, rows=len(frame),
                            first=int(frame["sample"].iloc[0]),
                            last=int(frame["sample"].iloc[-1]),
                            errors=int((frame["status"] != "ok").sum()))
            except OSError as exc:
                raise StorageError(
                    f"{part}: cannot write ({exc.strerror or exc}); no partial part is left, "
                    f"and `lvstab campaign resume {campaign.path}` completes the campaign "
                    "once the problem is fixed") from None
            bar.update(len(frame))
            if on_chunk is not None:
                on_chunk(i)
    finally:
        bar.close()
        client.cancel(list(futures))  # a stopped run leaves no work behind
    update_manifest(campaign.path, status="complete" if not campaign.missing() else
                    "incomplete")
    return open_campaign(campaign.path)


def run(config: CampaignConfig, out: str | Path, *, base: Path | None = None, workers: int = 2,
        scheduler: str | None = None, dashboard: bool = False, progress: bool = True,
        security: str | Path | None = None, scheduler_file: str | Path | None = None
        ) -> Campaign:
    """Create a campaign directory and compute it on a dask cluster (a local one, or
    the one at ``scheduler`` or in ``scheduler_file``:
    :func:`workflows.campaigns.cluster.dask_client`)."""
    from workflows.campaigns.cluster import check_cluster, dask_client

    check_cluster(workers=workers, scheduler=scheduler, security=security,
                  scheduler_file=scheduler_file)  # bad options: nothing written
    campaign = create(config, out, base=base)
    with dask_client(workers=workers, scheduler=scheduler, dashboard=dashboard,
                     security=security, scheduler_file=scheduler_file) as client:
        return execute(campaign, client, progress=progress)


def resume(path: str | Path, *, workers: int = 2, scheduler: str | None = None,
           dashboard: bool = False, progress: bool = True,
           security: str | Path | None = None, scheduler_file: str | Path | None = None
           ) -> Campaign:
    """Compute what an interrupted or damaged campaign is missing.

    Under the directory's lock: a missing or damaged manifest is rebuilt, parts that
    do not verify are moved to ``results/damaged/`` (kept, never deleted), and every
    missing part is computed (:mod:`workflows.campaigns.recovery`).
    """
    from workflows.campaigns.cluster import dask_client

    path = Path(path)
    if not path.is_dir():
        raise StorageError(f"{path}: not a campaign directory")
    with directory_lock(path, "campaign"):
        campaign = repair(path)
        if not campaign.missing():
            return campaign
        with dask_client(workers=workers, scheduler=scheduler, dashboard=dashboard,
                         security=security, scheduler_file=scheduler_file) as client:
            return execute(campaign, client, progress=progress)


def status(path: str | Path) -> CampaignStatus:
    """What a campaign directory holds, from its manifest and the files' hashes."""
    return campaign_status(path)


@dataclass(frozen=True)
class CampaignSummary:
    """The estimates of a campaign's results (:class:`uq.estimators.Summary`), their
    ``convergence`` on growing prefixes, whether the campaign is ``complete`` and how
    many ``samples`` its design has."""

    estimates: Summary
    convergence: list[dict]
    complete: bool
    samples: int
    control: dict | None = None

    def as_dict(self) -> dict:
        return {**self.estimates.as_dict(), "convergence": self.convergence,
                "complete": self.complete, "samples": self.samples,
                **({"control": self.control} if self.control is not None else {})}


def summary(path: str | Path, *, seed: int = 0) -> CampaignSummary:
    """Failure probability, onset statistics and their convergence."""
    campaign = open_campaign(path)
    results = campaign.results().sort_values("sample")
    if results.empty:
        raise InputError(f"{path}: no results yet; run or resume the campaign first")
    if campaign.vehicle.get("kind") == "databook":
        from workflows.campaigns.databook import book_summary

        return book_summary(campaign, results)
    ok = results["status"].eq("ok").to_numpy()
    s = summarise(results["onset_mach"].to_numpy(), results["onset_type"].to_numpy(),
                  results["censored"].to_numpy(), ok, campaign.config.m_req,
                  at_start=results["at_start"].to_numpy(), seed=seed)
    rows = convergence(results["onset_mach"].to_numpy(), results["censored"].to_numpy(), ok,
                       campaign.config.m_req)
    control = (margin_probabilities(results[ok], campaign.vehicle["control"]["requirements"],
                                    campaign.config.m_req)
               if controlled(campaign.vehicle) else None)
    return CampaignSummary(s, rows, not campaign.missing(), int(campaign.manifest["n_samples"]),
                           control)


def margin_events(results: pd.DataFrame, requirements: dict, m_req: float
                  ) -> dict[str, np.ndarray]:
    """Per solved sample and failure event of a controlled vehicle (bool arrays): the
    closed-loop onset below ``m_req``, each margin below its requirement somewhere along
    the trajectory (a margin with no crossover cannot fail), and their union; with the
    time columns (``solver.time_domain``) the divergence in time beside them (not in the
    union: the frozen-time answer and the time domain's, each with its interval)."""
    onset = failures(results["onset_mach"], results["censored"], m_req)
    events = requirement_events(results, requirements, {"closed_loop_onset": onset})
    if "time_diverged" in results:  # beside the frozen-time events, not in their union
        events["time_diverged"] = results["time_diverged"].to_numpy(dtype=bool)
    return events


def margin_probabilities(results: pd.DataFrame, requirements: dict, m_req: float) -> dict:
    """Each failure event's probability with its Clopper-Pearson 95 % interval."""
    return {**event_probabilities(margin_events(results, requirements, m_req), len(results)),
            "requirements": requirements, "m_req": m_req}
