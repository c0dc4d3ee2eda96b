"""The dask client a campaign runs on: a local cluster by default, any by address.

The local cluster has worker processes with one thread each (and one BLAS and torch
thread each) and listens on 127.0.0.1 only. Its dashboard is off unless asked for:
the scheduler's small HTTP server (health and metrics routes) still runs, on a
random loopback port, so it never collides with another cluster's 8787.
"""

from contextlib import contextmanager

from fem.errors import InputError

SINGLE_THREADED = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def local_cluster(workers: int, *, dashboard: bool = False):
    """A ``LocalCluster`` of ``workers`` single-threaded processes on 127.0.0.1."""
    from distributed import LocalCluster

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
