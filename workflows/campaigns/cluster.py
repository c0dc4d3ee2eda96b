"""The dask client a campaign runs on: a local cluster by default, any by address.

The local cluster has worker processes with one thread each (and one BLAS and torch
thread each), listens on 127.0.0.1 only, and speaks TLS with credentials made for
it alone (``distributed.security.Security.temporary()``): another local user who
finds its port cannot connect, let alone run code as the campaign's user. Its HTTP
endpoints (dashboard, JSON identity, metrics) are off unless ``dashboard`` is asked
for; the HTTP servers that remain answer no route, on random loopback ports.

An external cluster is reached by ``scheduler`` address; ``security`` (a dask
security configuration: a YAML file with the ``distributed.comm.tls`` keys) gives
its credentials (docs/campaign-format.md).
"""

import os
from contextlib import contextmanager
from pathlib import Path

from lvstab.errors import InputError

SINGLE_THREADED = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
# Worker settings for numeric tasks. Dask's defaults cost this kernel ~25 %: its
# profiler samples every thread's stack every 10 ms, and it spawns workers with
# MALLOC_TRIM_THRESHOLD_=65536, which hands freed memory back to the OS at once so
# every large temporary page-faults again. (benchmarks/campaign.py measures it.)
NUMERIC_WORKERS = {
    "distributed.worker.profile.enabled": False,
    "distributed.nanny.pre-spawn-environ": dict(SINGLE_THREADED),
    # Housekeeping at a pace for tasks of seconds, not milliseconds: on 2 cores the
    # scheduler's and workers' timers take CPU from the tasks. Event-loop watchdog
    # every 20 ms -> 1 s, host metrics every 0.5 s -> 5 s, memory check 0.1 s -> 1 s.
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.memory.monitor-interval": "1s",
}


NO_HTTP = {"distributed.scheduler.http.routes": [], "distributed.worker.http.routes": []}


def local_cluster(workers: int, *, dashboard: bool = False):
    """A ``LocalCluster`` of ``workers`` single-threaded processes on 127.0.0.1, TLS
    with temporary credentials; a ``Client(cluster)`` takes them from the cluster."""
    import dask
    from distributed import LocalCluster
    from distributed.security import Security

    settings = dict(NUMERIC_WORKERS)
    if not dashboard:
        settings.update(NO_HTTP)
    with dask.config.set(settings):
        return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                            host="127.0.0.1", protocol="tls://",
                            security=Security.temporary(),
                            dashboard_address="127.0.0.1:8787" if dashboard else "127.0.0.1:0",
                            scheduler_kwargs={"dashboard": dashboard}, env=SINGLE_THREADED,
                            silence_logs=40)


WORKERS_PER_CPU = 2  # --workers is at most this many times the machine's CPUs
SECURITY_KEYS = ("tls_ca_file", "tls_client_cert", "tls_client_key")


def max_workers() -> int:
    return WORKERS_PER_CPU * (os.cpu_count() or 1)


def load_security(path: str | Path):
    """A ``distributed.security.Security`` from a YAML file with the keys
    ``tls_ca_file``, ``tls_client_cert`` and ``tls_client_key`` (paths, relative to
    the file), encryption required."""
    from distributed.security import Security

    from lvstab.schema import read_yaml

    path = Path(path)
    data = read_yaml(path)
    if not isinstance(data, dict) or set(data) - set(SECURITY_KEYS) or not data:
        raise InputError(f"--security: {path}: expected a mapping with the keys "
                         f"{', '.join(SECURITY_KEYS)}")
    files = {}
    for key, value in data.items():
        file = (path.parent / str(value)) if not Path(str(value)).is_absolute() else Path(value)
        if not file.is_file():
            raise InputError(f"--security: {path}: {key}: no such file {str(file)[:200]!r}")
        files[key] = str(file)
    return Security(**files, require_encryption=True)


def scheduler_address(path: str | Path) -> str:
    """The address in a dask scheduler file (``dask scheduler --scheduler-file``,
    ``dask-jobqueue``, ``dask-mpi``: JSON with the key ``address``)."""
    import json

    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise InputError(f"--scheduler-file: no such file {str(path)[:200]!r} (the "
                         f"scheduler writes it when it starts)") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"--scheduler-file: {str(path)[:200]}: not a scheduler file "
                         f"({type(exc).__name__})") from None
    address = data.get("address") if isinstance(data, dict) else None
    if not isinstance(address, str) or "://" not in address:
        raise InputError(f"--scheduler-file: {str(path)[:200]}: expected JSON with an "
                         f"'address' such as tcp://10.0.0.5:8786")
    return address


def check_cluster(*, workers: int = 2, scheduler: str | None = None,
                  security: str | Path | None = None,
                  scheduler_file: str | Path | None = None) -> str | None:
    """One-line errors for the cluster options, before anything is started or written;
    the external scheduler's address (``None``: a local cluster)."""
    if scheduler is not None and scheduler_file is not None:
        raise InputError("--scheduler-file: give it or --scheduler, not both")
    if scheduler_file is not None:
        scheduler = scheduler_address(scheduler_file)
    if security is not None and scheduler is None:
        raise InputError("--security: only with --scheduler or --scheduler-file (the local "
                         "cluster makes its own credentials)")
    if scheduler is None and not 1 <= workers <= max_workers():
        raise InputError(f"--workers: expected an integer from 1 to {max_workers()} "
                         f"({WORKERS_PER_CPU} per CPU of this machine), got {workers}")
    return scheduler


@contextmanager
def dask_client(*, workers: int = 2, scheduler: str | None = None, dashboard: bool = False,
                security: str | Path | None = None, scheduler_file: str | Path | None = None):
    """Yield a ``distributed.Client``; close it (and a local cluster) afterwards.

    ``scheduler``: an external cluster's address, or ``scheduler_file`` the file its
    scheduler wrote (:func:`scheduler_address`), with ``security`` (a YAML file, see
    :func:`load_security`) when it speaks TLS; otherwise a local cluster of
    ``workers`` processes (at most :data:`WORKERS_PER_CPU` per CPU).
    """
    from distributed import Client

    scheduler = check_cluster(workers=workers, scheduler=scheduler, security=security,
                              scheduler_file=scheduler_file)
    if scheduler is not None:
        sec = load_security(security) if security is not None else None
        try:
            client = Client(scheduler, timeout="20s", security=sec)
        except (OSError, ValueError, TypeError) as exc:
            reason = " ".join(str(exc).split())[:200]
            raise InputError(f"--scheduler: cannot reach a dask scheduler at "
                             f"{scheduler[:200]!r} ({type(exc).__name__}: {reason})") from None
        try:
            yield client
        finally:
            client.close()
        return
    cluster = local_cluster(workers, dashboard=dashboard)
    client = Client(cluster)
    try:
        yield client
    finally:
        client.close()
        cluster.close()


def _import_task_module() -> bool:
    import torch

    import workflows.campaigns.evaluate  # noqa: F401  (torch, fem and the kernel with it)

    torch.set_num_threads(1)
    return True


def warm_up(client) -> float:
    """Import the task's modules on every worker (torch among them); seconds taken.

    Done before dispatch so that the first chunks do not carry the import time.
    """
    import time

    start = time.perf_counter()
    client.run(_import_task_module)
    return time.perf_counter() - start
