"""Atomic file writes: results on disk are complete or absent, never half-written."""

import hashlib
import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it replaces ``path`` at once."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # a short temporary name: a target name near the 255-byte limit must still work
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name[:40]}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp_path, 0o666 & ~umask)  # as an ordinary new file, not mkstemp's 0600
    try:
        yield tmp_path
        os.replace(tmp_path, path)
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


@contextmanager
def atomic_directory(path: str | Path) -> Iterator[Path]:
    """Yield a new staging directory beside ``path`` (an empty or missing directory); on
    success it becomes ``path`` at once, on any failure it is removed: the directory is
    there whole or not at all."""
    import shutil

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{path.name[:40]}.", dir=path.parent))
    try:
        yield staging
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(staging, 0o777 & ~umask)  # as an ordinary new directory, not mkdtemp's 0700
        if path.exists():
            path.rmdir()
        os.rename(staging, path)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise


def file_digest(path: str | Path) -> str:
    """SHA-256 of a file's bytes, read in blocks (a part or model of any size)."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def write_json(path: str | Path, data: object) -> Path:
    """``data`` as strict JSON (:func:`lvstab.jsonout.dumps`: an undefined number is
    ``null``), written atomically; a value with no JSON form is written as ``null`` and
    named in one line on stderr rather than losing the file."""
    import sys

    from lvstab.jsonout import dumps

    text, dropped = dumps(data)
    with atomic_path(path) as tmp:
        tmp.write_text(text + "\n")
    if dropped:
        print(f"lvstab: {path}: written as null (no JSON form): {', '.join(dropped)}",
              file=sys.stderr)
    return Path(path)


LOCK_FILE = ".lock"
_held: dict[Path, list] = {}  # directories this process holds: [file object, depth]


@contextmanager
def directory_lock(path: str | Path, what: str = "directory") -> Iterator[None]:
    """Hold the one-writer lock of directory ``path`` (``path/.lock``, ``fcntl.flock``).

    The operating system drops the lock when its holder exits, however it exits, so a
    killed writer never leaves a stale lock. Re-entrant within a process. A second
    writer is refused at once (:class:`lvstab.errors.StorageError`) with the holder's
    PID, which the holder writes into the lock file.
    """
    import fcntl

    from lvstab.errors import StorageError

    key = Path(path).resolve()
    if key in _held:
        _held[key][1] += 1
        try:
            yield
        finally:
            _held[key][1] -= 1
        return
    lock = open(key / LOCK_FILE, "a+")  # held until the block ends
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        lock.seek(0)
        holder = lock.read().strip() or "unknown"
        lock.close()
        raise StorageError(f"{path}: another process (PID {holder}) is writing this {what}; "
                           "wait for it to finish or stop it") from None
    lock.seek(0)
    lock.truncate()
    lock.write(f"{os.getpid()}\n")
    lock.flush()
    _held[key] = [lock, 1]
    try:
        yield
    finally:
        del _held[key]
        lock.close()  # releases the lock
