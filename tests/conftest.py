import os

# One thread per BLAS/OpenMP pool in the tests and in the commands they start: two xdist
# workers on two cores, each with its own dask workers, oversubscribe the CPU otherwise
# (spinning OpenMP threads slowed the end-to-end tests several times over).
for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

import numpy as np  # noqa: E402 (after the thread settings)
import pytest  # noqa: E402
import torch  # noqa: E402

torch.set_num_threads(1)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261214)
