"""A campaign directory's manifest, and its status from the manifest alone.

``manifest.json`` records what produced the campaign (hashes of its config, vehicle
and samples files, seed, design, package versions); ``results/records.jsonl`` gets
one line per result part as it is written: the part's SHA-256, row count, sample
range and failed solves. Reading the
status needs no more than that and the files' hashes: no PyTorch, no pandas, no
parquet reader (``lvstab campaign status`` answers in a fraction of a second).
"""

import json
import os
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

from lvstab.errors import StorageError
from lvstab.storage import atomic_path, file_digest, write_json

FORMAT = 3  # 3: input hashes in the manifest, part records (manifest or results/records.jsonl)
INPUTS = ("config.yaml", "vehicle.yaml", "samples.parquet")


def now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%S%z")


def part_name(index: int) -> str:
    return f"part-{index:05d}.parquet"


REBUILD_HINT = ("`lvstab campaign resume {path}` rebuilds it from config.yaml, "
                "samples.parquet and the parts that verify")


class ManifestDamaged(StorageError):
    """The manifest is missing or unreadable in a directory that holds a campaign."""


def read(path: str | Path) -> dict:
    """The manifest of a campaign directory, its format checked."""
    path = Path(path)
    manifest_path = path / "manifest.json"
    if not manifest_path.is_file():
        if (path / "config.yaml").is_file() and (path / "samples.parquet").is_file():
            raise ManifestDamaged(f"{path}: manifest.json is missing; "
                                  + REBUILD_HINT.format(path=path))
        raise StorageError(f"{path}: not a campaign directory (no manifest.json)")
    try:
        manifest = json.loads(manifest_path.read_text())
        if not isinstance(manifest, dict):
            raise ValueError("not a manifest")
        n, chunk, n_chunks = (manifest.get(k) for k in ("n_samples", "chunk", "n_chunks"))
        if manifest.get("format") == FORMAT and not (  # counts a reader loops over
                all(isinstance(v, int) and not isinstance(v, bool) for v in (n, chunk, n_chunks))
                and 1 <= n <= 10**8 and 1 <= chunk <= 4096 and n_chunks == -(-n // chunk)):
            raise ValueError("its sample and chunk counts are inconsistent")
    except (OSError, ValueError) as exc:
        raise ManifestDamaged(f"{path}: manifest.json is damaged ({type(exc).__name__}); "
                              + REBUILD_HINT.format(path=path)) from None
    if manifest.get("format") != FORMAT:
        found = manifest.get("format")
        raise StorageError(f"{path}: campaign format {found!r}, expected {FORMAT} (made by "
                           "another lvstab version; run the campaign again in a new "
                           "directory)")
    return manifest


def update(path: str | Path, **changes: object) -> dict:
    """Apply ``changes`` to the manifest (atomically) and return it."""
    manifest = read(path)
    manifest.update(changes, updated=now())
    write_json(Path(path) / "manifest.json", manifest)
    return manifest


RECORDS = "records.jsonl"  # in results/: one line per part written, appended


def records(path: str | Path, manifest: dict | None = None) -> dict[str, dict]:
    """The part records by chunk index (as a string): those of a format-3 manifest
    that kept them inside, then the append-only ``results/records.jsonl`` (a later
    line for a part wins; a torn last line, from a process killed while appending,
    is skipped, so that part counts as unverified and is recomputed)."""
    out = dict((manifest or {}).get("parts", {}))
    log = Path(path) / "results" / RECORDS
    if log.is_file():
        for line in log.read_text(errors="replace").splitlines():
            try:
                record = json.loads(line)
                out[str(int(record["index"]))] = record
            except (ValueError, KeyError, TypeError):
                continue
    return out


def record_part(path: str | Path, index: int, *, rows: int, first: int, last: int,
                errors: int) -> None:
    """Note a result part as written: its hash, rows, sample range and failed solves.

    One line appended to ``results/records.jsonl`` (and flushed to disk), so noting a
    part costs the same however many came before it: a campaign of 10^7 samples is
    limited by its cluster, not by rewriting a growing manifest.
    """
    path = Path(path)
    part = path / "results" / part_name(index)
    record = {"index": int(index), "file": part_name(index), "sha256": file_digest(part),
              "rows": int(rows), "first_sample": int(first), "last_sample": int(last),
              "errors": int(errors)}
    with open(path / "results" / RECORDS, "a") as log:
        log.write(json.dumps(record) + "\n")
        log.flush()
        os.fsync(log.fileno())


def forget_parts(path: str | Path, indices: list[int]) -> None:
    """Drop the records of parts set aside (the log rewritten atomically)."""
    path, drop = Path(path), {str(i) for i in indices}
    manifest = read(path)
    keep = {k: v for k, v in records(path, manifest).items() if k not in drop}
    if "parts" in manifest:  # a format-3 manifest's own records move to the log
        manifest.pop("parts")
        write_json(path / "manifest.json", manifest)
    with atomic_path(path / "results" / RECORDS) as tmp:
        tmp.write_text("".join(json.dumps({**r, "index": int(k)}) + "\n"
                               for k, r in sorted(keep.items(), key=lambda kv: int(kv[0]))))


def part_problems(path: str | Path, manifest: dict,
                  known: dict[str, dict] | None = None) -> dict[int, str]:
    """The present result parts that do not verify, by chunk index, with the reason:
    no record (written by a run that stopped before noting it), or bytes that are not
    those recorded (truncated, changed, copied from elsewhere). ``known``: the
    :func:`records`, if the caller has read them already."""
    path, out = Path(path), {}
    known = records(path, manifest) if known is None else known
    for i in range(int(manifest["n_chunks"])):
        part = path / "results" / part_name(i)
        if not part.is_file():
            continue
        record = known.get(str(i))
        if record is None:
            out[i] = "not recorded"
        elif file_digest(part) != record.get("sha256"):
            out[i] = "its bytes are not those recorded (SHA-256 differs)"
    return out


def damage_message(path: str | Path, problems: dict[int, str]) -> str:
    """One line naming the parts that do not verify and the command that repairs them."""
    names = ", ".join(f"{part_name(i)} ({why})" for i, why in sorted(problems.items()))
    return (f"{path}: damaged result parts: {names}; `lvstab campaign resume {path}` moves "
            "them to results/damaged/ and recomputes them")


@dataclass(frozen=True)
class CampaignStatus:
    """What a campaign directory holds.

    ``status``: ``complete``, ``incomplete`` or ``not started``; ``samples``: in the
    design; ``computed``: rows in verified parts; ``errors``: failed solves among them;
    ``chunks``, ``chunks_missing``; ``missing``, ``damaged`` (a hash or record that does
    not match), ``unverified`` (a part without a record: written by a run that stopped
    before noting it) by file name; and what produced it.
    """

    path: str
    status: str
    samples: int
    computed: int
    errors: int
    chunks: int
    chunks_missing: int
    missing: list[str] = field(default_factory=list)
    damaged: list[str] = field(default_factory=list)
    unverified: list[str] = field(default_factory=list)
    changed_inputs: list[str] = field(default_factory=list)
    config_hash: str = ""
    created: str = ""
    seed: int = 0
    design: str = ""
    versions: dict = field(default_factory=dict)

    @property
    def healthy(self) -> bool:
        """Complete and sound: every part present and verified, no input changed."""
        return not (self.missing or self.damaged or self.unverified or self.changed_inputs)

    def as_dict(self) -> dict:
        d = asdict(self)
        d["failed"] = self.errors  # the old name of "errors", kept for one version
        return d


def status(path: str | Path) -> CampaignStatus:
    """The status from the manifest and the files' hashes."""
    path = Path(path)
    m = read(path)
    files = m.get("files", {})
    changed = [name for name in INPUTS
               if not (path / name).is_file() or file_digest(path / name) != files.get(name)]
    known = records(path, m)
    problems = part_problems(path, m, known)
    missing, damaged, unverified = [], [], []
    computed = errors = 0
    for i in range(int(m["n_chunks"])):
        name = part_name(i)
        if not (path / "results" / name).is_file():
            missing.append(name)
        elif i in problems:
            (unverified if str(i) not in known else damaged).append(name)
        else:
            computed += int(known[str(i)]["rows"])
            errors += int(known[str(i)]["errors"])
    n_missing = len(missing) + len(damaged) + len(unverified)
    state = ("complete" if n_missing == 0 else
             "not started" if len(missing) == int(m["n_chunks"]) else "incomplete")
    return CampaignStatus(str(path), state, int(m["n_samples"]), computed, errors,
                          int(m["n_chunks"]), n_missing, missing, damaged, unverified,
                          changed, m.get("config_hash", ""), m.get("created", ""),
                          int(m.get("seed", 0)), m.get("design", ""), m.get("versions", {}))
