"""The dask client a campaign runs on: a local cluster by default, any by address.

The local cluster has worker processes with one thread each (and one BLAS and torch
thread each) and listens on 127.0.0.1 only. Its dashboard is off unless asked for:
the scheduler's small HTTP server (health and metrics routes) still runs, on a
random loopback port, so it never collides with another cluster's 8787.
"""

from contextlib import contextmanager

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


def local_cluster(workers: int, *, dashboard: bool = False):
    """A ``LocalCluster`` of ``workers`` single-threaded processes on 127.0.0.1."""
    import dask
    from distributed import LocalCluster

    with dask.config.set(NUMERIC_WORKERS):
        return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                            host="127.0.0.1",
                            dashboard_address="127.0.0.1:8787" if dashboard else "127.0.0.1:0",
                            scheduler_kwargs={"dashboard": dashboard}, env=SINGLE_THREADED,
                            silence_logs=40)


@contextmanager
def dask_client(*, workers: int = 2, scheduler: str | None = None, dashboard: bool = False):
    """Yield a ``distributed.Client``; close it (and a local cluster) afterwards."""
    from distributed import Client

    if scheduler is not None:
        try:
            client = Client(scheduler, timeout="20s")
        except OSError as exc:
            raise InputError(f"--scheduler: cannot reach a dask scheduler at {scheduler!r} "
                             f"({exc})") from None
        try:
            yield client
        finally:
            client.close()
        return
    if workers < 1:
        raise InputError(f"--workers: expected an integer >= 1, got {workers}")
    cluster = local_cluster(workers, dashboard=dashboard)
    client = Client(cluster)
    try:
        yield client
    finally:
        client.close()
        cluster.close()


def _import_task_module() -> bool:
    import torch

    import workflows.evaluate  # noqa: F401  (torch, fem and the kernel with it)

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
