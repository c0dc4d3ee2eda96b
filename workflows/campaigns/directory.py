"""A campaign directory on disk: the :class:`Campaign` it opens to, its inputs read and
checked, and its first manifest.

Layout::

    config.yaml        the normalised campaign config
    vehicle.yaml       the vehicle it runs on (a copy: the campaign does not depend
                       on files elsewhere)
    manifest.json      hashes, seed, package versions, counts, status
    samples.parquet    every sample's parameter values, drawn before any dispatch
    results/part-NNNNN.parquet   one file per chunk of samples, written atomically

Below both :mod:`workflows.campaigns.lifecycle` (create, execute, resume) and
:mod:`workflows.campaigns.recovery` (repair): each reads directories through this module, and
neither imports the other's way back.
"""

import platform
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

import pandas as pd

from fem.flight.definition.spec import BUILT_IN, VehicleSpec, load_vehicle_spec
from lvstab.errors import StorageError
from lvstab.schema import parse_yaml
from lvstab.storage import file_digest
from workflows.campaigns.columns import belongs, campaign_columns
from workflows.campaigns.config import CampaignConfig
from workflows.campaigns.manifest import FORMAT, INPUTS, damage_message, now, part_problems
from workflows.campaigns.manifest import read as read_manifest
from workflows.campaigns.stiffness_field import stored_form

PACKAGES = ("lvstab", "torch", "numpy", "scipy", "pandas", "pyarrow", "dask", "distributed")


def _versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def resolve_vehicle(config: CampaignConfig, base: Path | None) -> dict:
    """The vehicle spec (as a plain dict) that a campaign runs on."""
    if config.vehicle in BUILT_IN:
        return BUILT_IN[config.vehicle]().model_dump(mode="json")
    path = Path(config.vehicle)
    if not path.is_absolute() and base is not None:
        path = base / path
    from fem.flight.databook.plant import is_databook_file

    if is_databook_file(path):  # kept as written: its paths are in the file's units
        from fem.flight.databook.spec import databook_spec
        from lvstab.schema import read_yaml

        data = read_yaml(path)
        databook_spec(data, f"{path}: ")
        return data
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

    def damaged(self) -> dict[int, str]:
        """Present parts that do not verify against the manifest, with the reason."""
        return part_problems(self.path, self.manifest)

    def results(self) -> pd.DataFrame:
        """All stored result rows, verified: every part's SHA-256 as recorded when it was
        written, its columns the campaign's, each sample once and in its own chunk.

        A damaged campaign is refused with one line naming the parts and the command
        that repairs them (:class:`lvstab.errors.StorageError`).
        """
        problems = self.damaged()
        if problems:
            raise StorageError(damage_message(self.path, problems))
        columns = campaign_columns(self.config, self.vehicle)
        frames = []
        for i in range(self.manifest["n_chunks"]):
            part = self.part_path(i)
            if not part.is_file():
                continue
            frame = pd.read_parquet(part)
            if not belongs(frame, columns, self.samples["sample"].to_numpy()[self.chunk_rows(i)]):
                raise StorageError(f"{part}: not a part of chunk {i} of this campaign (its "
                                   "columns or samples differ); the directory is mixed with "
                                   "another campaign")
            frames.append(frame)
        if not frames:
            return pd.DataFrame(columns=columns)
        return pd.concat(frames, ignore_index=True)


def new_manifest(path: Path, config: CampaignConfig, vehicle: dict, n: int, *,
                 created: str | None = None) -> dict:
    """The manifest of a campaign directory's inputs (no parts recorded yet)."""
    files = {name: file_digest(path / name) for name in INPUTS}
    return {
        "format": FORMAT,
        "config_hash": config.digest(vehicle),
        "samples_hash": files["samples.parquet"],  # each input hashed once
        "files": files,
        "seed": config.design.seed, "design": config.design.method,
        "n_samples": n, "chunk": config.solver.chunk,
        "n_chunks": -(-n // config.solver.chunk), "parameters": config.names,
        "created": created or now(), "versions": _versions(),
        "status": "created",  # part records: results/records.jsonl
    }


def read_inputs(path: Path, problem: str) -> tuple[CampaignConfig, dict]:
    """``config.yaml`` and ``vehicle.yaml`` of a campaign directory, validated; an
    unreadable one is a :class:`StorageError` starting with ``problem``."""
    try:
        config = CampaignConfig.model_validate(stored_form(parse_yaml(
            (path / "config.yaml").read_text(), "config.yaml")))
        vehicle = parse_yaml((path / "vehicle.yaml").read_text(), "vehicle.yaml")
        if isinstance(vehicle, dict) and vehicle.get("kind") == "databook":
            from fem.flight.databook.spec import databook_spec

            databook_spec(vehicle)
        else:
            VehicleSpec.model_validate(vehicle)
    except (OSError, ValueError) as exc:  # parse_yaml's InputError is a ValueError
        raise StorageError(f"{path}: {problem} ({type(exc).__name__}: "
                           f"{str(exc).splitlines()[0]})") from None
    return config, vehicle


def open_campaign(path: str | Path) -> Campaign:
    """Open and check a campaign directory: complete, and unchanged since creation."""
    path = Path(path)
    manifest = read_manifest(path)
    config, vehicle = read_inputs(path, "damaged campaign directory")
    if config.digest(vehicle) != manifest["config_hash"]:
        raise StorageError(f"{path}: config.yaml or vehicle.yaml changed since the campaign "
                           "was created; start a new campaign in another directory")
    samples_path = path / "samples.parquet"
    if not samples_path.is_file() or file_digest(samples_path) != manifest["samples_hash"]:
        raise StorageError(f"{path}: samples.parquet is missing or changed since the campaign "
                           "was created")
    return Campaign(path, config, vehicle, manifest, pd.read_parquet(samples_path))
