"""Work that runs on one thread of its own, whatever the process was set to."""

from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def one_thread() -> Iterator[None]:
    """PyTorch and NumPy's BLAS on one thread inside, the caller's settings restored
    after: the numbers are the same whatever the machine's core count or
    ``torch.set_num_threads``, and a process at work on another core costs nothing
    (OpenMP threads of a step of a few milliseconds wait on a busy core: 5.9 ms per
    Adam step instead of 1.4 ms when measured; two threads were no faster
    on an idle machine for the surrogate's training or the calibration's small
    batches, docs/performance.md)."""
    import torch
    from threadpoolctl import threadpool_limits

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        with threadpool_limits(1):
            yield
    finally:
        torch.set_num_threads(threads)
