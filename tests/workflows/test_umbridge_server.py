"""``lvstab serve``: the onset model to UM-Bridge clients
(workflows.interfaces.umbridge_server), driven by
the ``umbridge`` package's own client from the test process while the server runs as
its own process."""

import json
import re
import signal
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
import requests
import umbridge

from tests.workflows.test_cli import lvstab

ROOT = Path(__file__).parents[2]
NOMINAL = [1.0, 1.0, 1.0, 1.0, 7.0e6]

pytestmark = pytest.mark.xdist_group("serve")


def start(*args: str) -> tuple[subprocess.Popen, str]:
    """``lvstab serve --port 0 ARGS`` as a process; its URL once it listens."""
    proc = subprocess.Popen([sys.executable, "-m", "workflows.cli", "serve", "--port", "0",
                             *args], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    line = proc.stdout.readline()
    url = re.search(r"http://[0-9.]+:\d+", line)
    assert url, line + proc.stderr.read()
    return proc, url.group(0)


@pytest.fixture(scope="module")
def server():
    proc, url = start()
    yield proc, url
    if proc.poll() is None:
        proc.kill()
        proc.wait()


def test_a_client_in_another_process_gets_the_onsets_of_lvstab_sweep(server):
    """The umbridge client's Evaluate, Gradient and ApplyJacobian against ``lvstab sweep``
    at the same parameters and ``lvstab.evaluate``'s gradient (the same kernel: equal to
    round-off of the batch; a row alone or in a batch moves the gradient by < 1e-7)."""
    import lvstab as api

    _, url = server
    model = umbridge.HTTPModel(url, "onset")
    assert model.get_input_sizes() == [5] and model.get_output_sizes() == [1, 3]
    assert model.supports_evaluate() and model.supports_gradient()
    x = [0.95, 1.0, 1.0, 1.0, 7.0e6]
    (onset,), flags = model([x])
    # the sweep on the campaign's reduced basis, as the server (the sweep's default, the
    # full model, is within 3e-5 Mach of it: docs/model.md); located to 1e-3 and smoothed by
    # the secant step, the same numbers to round-off
    sweep = json.loads(lvstab("sweep", "--set", "stiffness_scale=0.95", "--method",
                              "reduced", "--json").stdout)
    assert onset == pytest.approx(sweep["onset"]["mach"], abs=1e-9)
    assert flags == [0.0, 0.0, 0.0]
    grad = np.array(model.gradient(0, 0, [x], [2.0]))
    rows = api.evaluate(np.array([x]), outputs=["gradient"])
    expected = 2.0 * rows.filter(like="d_onset_d_").to_numpy()[0]
    np.testing.assert_allclose(grad, expected, rtol=1e-6)
    jv = model.apply_jacobian(0, 0, [x], [1.0, 0.0, 0.0, 0.0, 0.0])
    assert jv[0] == pytest.approx(expected[0] / 2.0, rel=1e-6)


@pytest.mark.parametrize(("body", "kind", "message"), [
    (b"not json", "InvalidInput", "not JSON"),
    (json.dumps({"name": "flutter", "input": [NOMINAL]}), "ModelNotFound", "not found"),
    (json.dumps({"name": "onset", "input": [NOMINAL[:4]]}), "InvalidInput",
     "expected one vector of 5 numbers"),
    (json.dumps({"name": "onset", "input": [[1.0, 1.0, 1.0, 1.0, "x"]]}), "InvalidInput",
     "expected numbers"),
    ('{"name": "onset", "input": [[1.0, NaN, 1.0, 1.0, 7e6]]}', "InvalidInput",
     "finite numbers"),
    (json.dumps({"name": "onset", "input": [[0.0, 1.0, 1.0, 1.0, 7e6]]}), "InvalidInput",
     "stiffness_scale = 0 is outside (0, inf)"),
    (json.dumps({"name": "onset", "input": [NOMINAL, NOMINAL]}), "InvalidInput",
     "expected one vector"),
])
def test_malformed_requests_are_refused_and_the_server_goes_on(server, body, kind, message):
    _, url = server
    r = requests.post(f"{url}/Evaluate", data=body, timeout=60)
    assert r.status_code == 400
    error = r.json()["error"]
    assert error["type"] == kind and message in error["message"]
    ok = requests.post(f"{url}/Evaluate", json={"name": "onset", "input": [NOMINAL]},
                       timeout=120)
    assert ok.status_code == 200 and ok.json()["output"][1] == [0.0, 0.0, 0.0]


def test_a_request_too_large_is_refused(server):
    _, url = server
    r = requests.post(f"{url}/Evaluate", data=b"[" + b"1.0," * 40_000 + b"1.0]", timeout=60)
    assert r.status_code == 413
    assert requests.get(f"{url}/Info", timeout=10).json() == {"protocolVersion": 1.0,
                                                               "models": ["onset"]}


def test_a_gradient_where_none_is_defined_is_a_umbridge_error(server):
    """At a tenth of the stiffness the onset is at the sweep's start: no crossing to
    differentiate, said so (the value itself is served, flagged)."""
    _, url = server
    x = [0.1, 1.0, 1.0, 1.0, 7.0e6]
    model = umbridge.HTTPModel(url, "onset")
    (onset,), flags = model([x])
    assert onset == 0.05 and flags == [0.0, 1.0, 0.0]
    with pytest.raises(Exception, match="no gradient here"):
        model.gradient(0, 0, [x], [1.0])


@pytest.mark.slow  # 200 onsets: about a minute
def test_200_requests_from_8_clients_all_answered_in_batches(server):
    """Eight client threads, 25 requests each, every one answered with its own onset
    (the stiffer, the later: each thread's rows are checked against one batch of
    ``lvstab.evaluate``); the server computed them in far fewer kernel calls than
    requests, and its memory grew by less than 200 MB."""
    import lvstab as api

    proc, url = server
    rss = lambda: int(re.search(r"VmRSS:\s+(\d+)", Path(f"/proc/{proc.pid}/status")  # noqa: E731
                             .read_text()).group(1)) * 1024
    before = rss()
    stats0 = requests.get(f"{url}/Stats", timeout=10).json()
    rng = np.random.default_rng(7)
    x = np.column_stack([rng.uniform(0.9, 1.1, 200), np.ones((200, 3)),
                         rng.uniform(6.8e6, 7.2e6, 200)])
    answers = [None] * 200

    def client(k: int) -> None:
        model = umbridge.HTTPModel(url, "onset")
        for i in range(k, 200, 8):
            answers[i] = model([x[i].tolist()])[0][0]

    threads = [threading.Thread(target=client, args=(k,)) for k in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=600)
    assert all(a is not None for a in answers)
    expected = api.evaluate(x)["onset_mach"].to_numpy()
    np.testing.assert_allclose(answers, expected, atol=1e-9)
    stats = requests.get(f"{url}/Stats", timeout=10).json()
    assert stats["requests"] - stats0["requests"] == 200
    assert stats["batches"] - stats0["batches"] <= 200 / 4 and stats["largest_batch"] >= 8
    assert rss() - before < 200 * 2**20


def test_sigterm_stops_it_cleanly_and_a_public_host_is_warned_about():
    proc, url = start("--host", "0.0.0.0")
    try:
        assert requests.get(f"{url.replace('0.0.0.0', '127.0.0.1')}/Info",
                            timeout=10).status_code == 200
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=60) == 0
        err = proc.stderr.read()
        assert "no authentication" in err and "Traceback" not in err
    finally:
        if proc.poll() is None:
            proc.kill()


def test_bad_options_are_one_line_exit_2():
    r = lvstab("serve", "--port", "70000")
    assert r.returncode == 2 and "--port: expected 0 to 65535" in r.stderr
