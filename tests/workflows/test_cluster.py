"""The local cluster is not open to other local users (issue 16, point 2): TLS with
credentials made for it alone, no HTTP routes without --dashboard; and the cluster
options' bad input ends in one line, exit 2."""

import urllib.error
import urllib.request

import pytest

from tests.workflows.test_cli import lvstab
from workflows.campaigns.cluster import local_cluster, max_workers


@pytest.fixture(scope="module")
def cluster():
    with local_cluster(1) as c:
        yield c


def test_the_cluster_speaks_tls_and_the_campaigns_client_gets_in(cluster):
    from distributed import Client

    assert cluster.scheduler_address.startswith("tls://127.0.0.1:")
    with Client(cluster) as client:  # takes the cluster's credentials
        assert client.submit(sum, [1, 2]).result() == 3


INTRUDER = """
import sys
from distributed import Client
from distributed.security import Security
address, how = sys.argv[1], sys.argv[2]
kwargs = {"security": Security.temporary()} if how == "other" else {}
if how == "tcp":
    address = address.replace("tls://", "tcp://")
try:
    client = Client(address, timeout="5s", **kwargs)
except Exception as exc:
    print("refused:", type(exc).__name__)
    sys.exit(3)
print("connected:", client.run_on_scheduler(lambda: "ran on the scheduler"))
"""


@pytest.mark.parametrize("how", ["tcp", "none", "other"])
def test_a_client_without_the_clusters_credentials_is_refused(cluster, how):
    """What another local user can try with the port from /proc/net/tcp, in a process
    of its own: plain TCP, TLS without credentials, TLS with credentials of its own."""
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-c", INTRUDER, cluster.scheduler_address, how],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 3 and "refused:" in r.stdout, (r.stdout, r.stderr[-500:])
    assert "ran on the scheduler" not in r.stdout


def test_no_http_routes_without_the_dashboard(cluster):
    """The scheduler's JSON identity (which names its address) and metrics are not
    served: every route answers 404."""
    port = cluster.scheduler.http_server.port
    for route in ("json/identity.json", "metrics", "health", "info/main/workers.html"):
        with pytest.raises(urllib.error.HTTPError) as info:
            urllib.request.urlopen(f"http://127.0.0.1:{port}/{route}", timeout=5)
        assert info.value.code == 404, route


@pytest.mark.parametrize(("args", "message"), [
    (["--workers", "0"], "--workers: expected an integer from 1 to"),
    (["--workers", str(10**4)], "per CPU of this machine"),
    (["--scheduler", "not a url"], "--scheduler: cannot reach a dask scheduler"),
    (["--security", "x.yaml"], "--security: only with --scheduler"),
])
def test_cluster_options_bad_input(args, message, tmp_path):
    r = lvstab("campaign", "run", "--out", str(tmp_path / "c"), "--samples", "4", *args)
    assert r.returncode == 2 and message in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr
    assert max_workers() >= 2


def test_security_file_is_checked(tmp_path):
    from lvstab.errors import InputError
    from workflows.campaigns.cluster import load_security

    bad = tmp_path / "sec.yaml"
    bad.write_text("tls_ca_file: ca.pem\nverify: false\n")
    with pytest.raises(InputError, match="expected a mapping with the keys"):
        load_security(bad)
    bad.write_text("tls_ca_file: ca.pem\n")
    with pytest.raises(InputError, match="tls_ca_file: no such file"):
        load_security(bad)
