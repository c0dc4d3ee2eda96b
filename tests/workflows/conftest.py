"""The dask cluster the campaign tests share: the one the command line starts."""

import pytest

from workflows.campaigns.cluster import local_cluster


@pytest.fixture(scope="module")
def cluster():
    """The same cluster the command line starts (2 workers, TLS), in-process."""
    with local_cluster(2) as c:
        yield c


@pytest.fixture
def client(cluster):
    from distributed import Client
    with Client(cluster) as c:
        yield c
