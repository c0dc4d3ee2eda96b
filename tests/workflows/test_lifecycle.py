"""Campaigns on a real local dask cluster: completeness, determinism, faults, errors."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from lvstab.errors import StorageError
from lvstab.schema import validate
from tests.workflows.refusals import assert_refused
from workflows.campaigns.cluster import local_cluster
from workflows.campaigns.config import CampaignConfig, default_campaign
from workflows.campaigns.lifecycle import create, execute, open_campaign, run, status, summary

ROOT = Path(__file__).parents[2]

SECTION_11 = """\
vehicle: default                        # or a path to a vehicle file
parameters:                             # names of section 10; others stay nominal
  stiffness_scale: {dist: normal, mean: 1.0, std: 0.05}
  normal_force_scale: {dist: uniform, low: 0.8, high: 1.2}
  chamber_pressure: {dist: lognormal, mean: 7.0e6, std: 2.45e5}
  nose_drag_scale: {dist: truncnormal, mean: 1.0, std: 0.1, low: 0.7, high: 1.3}
correlation: null                       # or a matrix in the order listed above
design: {method: lhs, samples: 512, seed: 2026}   # mc | lhs | sobol
mach: {min: 0.05, max: 2.8}
m_req: 0.9
"""

# Its module-scoped fixtures are built once: every test of the module on one xdist worker.
pytestmark = pytest.mark.xdist_group("campaign")


def small(samples: int = 16, chunk: int = 4, **changes) -> CampaignConfig:
    data = yaml.safe_load(SECTION_11)
    data["design"]["samples"] = samples
    data["solver"] = {"chunk": chunk}
    data.update(changes)
    return validate(CampaignConfig, data)


@pytest.fixture(scope="module")
def reference(cluster, tmp_path_factory):
    """An uninterrupted run of the small campaign on the two-worker cluster."""
    from distributed import Client
    out = tmp_path_factory.mktemp("ref") / "campaign"
    with Client(cluster) as c:
        campaign = execute(create(small(), out), c, progress=False)
    return campaign.results().sort_values("sample").reset_index(drop=True)


def sorted_results(path) -> pd.DataFrame:
    return open_campaign(path).results().sort_values("sample").reset_index(drop=True)


def test_section_11_example_is_accepted_unchanged():
    config = validate(CampaignConfig, yaml.safe_load(SECTION_11))
    assert config.design.samples == 512 and config.names[2] == "chamber_pressure"
    assert default_campaign().design.seed == 2026


def test_every_sample_once_with_inputs_stored(reference):
    assert reference["sample"].tolist() == list(range(16))
    assert (reference["status"] == "ok").all()
    assert set(reference.columns) >= {"sample", "stiffness_scale", "normal_force_scale",
                                      "nose_drag_scale", "friction_scale", "chamber_pressure",
                                      "onset_mach", "onset_type", "censored", "status"}
    assert (reference["friction_scale"] == 1.0).all()  # not sampled: nominal
    assert reference["onset_mach"].between(0.6, 1.6).all()


def test_same_results_on_one_worker_and_through_a_scheduler_address(tmp_path, reference,
                                                                       cluster):
    from distributed import Client

    with local_cluster(1) as one, Client(one) as c:
        execute(create(small(), tmp_path / "one"), c, progress=False)
    pd.testing.assert_frame_equal(sorted_results(tmp_path / "one"), reference)
    run(small(), tmp_path / "remote", scheduler=cluster.scheduler_address,
        security=security_file(cluster, tmp_path), progress=False)
    pd.testing.assert_frame_equal(sorted_results(tmp_path / "remote"), reference)


def security_file(cluster, folder):
    """The cluster's client credentials as an external cluster's user gets them: PEM
    files and the YAML that ``--security`` reads."""
    sec = cluster.security
    (folder / "ca.pem").write_text(sec.tls_ca_file)
    (folder / "client.pem").write_text(sec.tls_client_cert)
    (folder / "client.key").write_text(sec.tls_client_key)
    (folder / "security.yaml").write_text(
        "tls_ca_file: ca.pem\ntls_client_cert: client.pem\ntls_client_key: client.key\n")
    return folder / "security.yaml"


def test_worker_killed_mid_campaign(tmp_path, client, reference):
    pids = list(client.run(os.getpid).values())
    killed = []

    def kill_one(chunk: int) -> None:
        if not killed:
            os.kill(pids[0], signal.SIGKILL)
            killed.append(chunk)

    campaign = execute(create(small(), tmp_path / "c"), client, progress=False, on_chunk=kill_one)
    assert killed and not campaign.missing()
    pd.testing.assert_frame_equal(sorted_results(tmp_path / "c"), reference)
    client.wait_for_workers(2, timeout=60)  # the nanny restarts it for the next tests


@pytest.mark.slow  # half a minute; resuming a partial campaign: test_integrity, by default
def test_main_process_killed_then_resumed(tmp_path, reference):
    config = tmp_path / "c.yaml"
    data = yaml.safe_load(SECTION_11)
    data["design"]["samples"] = 16
    data["solver"] = {"chunk": 4}
    config.write_text(yaml.safe_dump(data, sort_keys=False))  # parameter order matters
    out = tmp_path / "run"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-m", "workflows.cli", "campaign", "run", str(config),
                             "--out", str(out), "--no-progress", "--workers", "1"],
                            cwd=tmp_path, env=env, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline and not list((out / "results").glob("part-*.parquet")):
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    parts = list((out / "results").glob("part-*.parquet"))
    assert 1 <= len(parts) < 4, "the kill must land mid-campaign"
    before = status(out)
    assert before.status == "incomplete"
    done = subprocess.run([sys.executable, "-m", "workflows.cli", "campaign", "resume", str(out),
                           "--no-progress", "--workers", "1", "--json"], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["n"] == 16
    pd.testing.assert_frame_equal(sorted_results(out), reference)


def test_resume_refuses_a_changed_config(tmp_path, reference):
    campaign = create(small(), tmp_path / "c")
    text = (campaign.path / "config.yaml").read_text().replace("m_req: 0.9", "m_req: 0.95")
    (campaign.path / "config.yaml").write_text(text)
    with pytest.raises(StorageError, match="changed since the campaign was created"):
        open_campaign(campaign.path)


def test_a_failing_sample_is_recorded_and_the_campaign_goes_on(tmp_path, client):
    """Chamber pressures down to 0.1 MPa: the motor cannot lift the vehicle there."""
    config = small(8, 4, parameters={
        "chamber_pressure": {"dist": "uniform", "low": 1.0e5, "high": 7.0e6}})
    campaign = execute(create(config, tmp_path / "c"), client, progress=False)
    results = campaign.results()
    failed = results[results["status"] == "failed"]
    assert len(results) == 8 and 0 < len(failed) < 8
    assert failed["message"].str.contains("thrust at lift-off").all()
    assert (results.loc[results["status"] == "ok", "onset_mach"] > 0).all()
    s = summary(campaign.path).estimates
    assert s.errors == len(failed) and s.n == 8 - len(failed)


def test_summary_of_a_directory_that_is_not_a_campaign(tmp_path):
    out = subprocess.run([sys.executable, "-m", "workflows.cli", "campaign", "summary",
                          "--json", str(tmp_path)], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 2 and "not a campaign directory (no manifest.json)" in out.stderr


@pytest.mark.parametrize(("edit", "message"), [
    (lambda d: d["parameters"].update(stiffnes={"dist": "normal", "mean": 1, "std": 0.1}),
     "parameters: unknown parameter 'stiffnes'; allowed: stiffness_scale"),
    (lambda d: d["parameters"]["stiffness_scale"].update(std=-0.05),
     "parameters.stiffness_scale.normal.std: Input should be greater than 0"),
    (lambda d: d.update(correlation=[[1, 0.9, 0.9, 0], [0.9, 1, -0.9, 0], [0.9, -0.9, 1, 0],
                                     [0, 0, 0, 1]]), "correlation: matrix is not positive"),
    (lambda d: d.update(mach={"min": 2.8, "max": 0.05}), "mach: min must be below max"),
    (lambda d: d["design"].update(samples=0), "design.samples: Input should be greater than"),
    (lambda d: d.update(model="newton"), "model.preset: Input should be 'paper', "
                                         "'consistent-loads' or 'body-frame'"),
    (lambda d: d.update(model={"velocity_terms": "sideways"}),
     "model.velocity_terms: Input should be 'paper', 'reversed' or 'off'"),
])
def test_bad_configs_get_one_line_exit_2_and_no_directory(tmp_path, edit, message):
    data = yaml.safe_load(SECTION_11)
    edit(data)
    assert_refused(tmp_path, data, message)


@pytest.mark.parametrize("dashboard", [False, True])
def test_local_cluster_listens_on_loopback_dashboard_only_when_asked(dashboard):
    import urllib.error
    import urllib.request

    with local_cluster(1, dashboard=dashboard) as c:
        assert c.scheduler_address.startswith("tls://127.0.0.1:")
        port = c.scheduler.http_server.port
        assert (port == 8787) == dashboard
        try:
            code = urllib.request.urlopen(f"http://127.0.0.1:{port}/status", timeout=10).status
        except urllib.error.HTTPError as exc:
            code = exc.code
        assert (code == 200) == dashboard


def test_a_chunk_runs_under_the_campaign_model_form_and_flags_at_start():
    """The task itself (no cluster): the campaign's model form replaces the vehicle's
    (body frame: no elastic onset), and a sample unstable at the sweep start carries
    at_start with its onset at mach.min."""
    from fem.flight.definition.vehicle import default_vehicle
    from workflows.campaigns.columns import RESULT_COLUMNS
    from workflows.campaigns.evaluate import evaluate_chunk
    from workflows.campaigns.task import TaskSettings

    spec = default_vehicle().spec.model_dump(mode="json")
    samples = pd.DataFrame({"sample": [0, 1], "stiffness_scale": [1.0, 0.1]})
    mach = {"min": 0.05, "max": 2.8}
    paper = evaluate_chunk(spec, TaskSettings(), mach, samples)
    assert list(paper.columns) == list(RESULT_COLUMNS)
    assert paper["at_start"].tolist() == [False, True]
    assert paper["onset_mach"][1] == 0.05 and not paper["censored"][1]
    body = evaluate_chunk(spec, TaskSettings(model="body-frame"), mach, samples.iloc[:1])
    assert bool(body["censored"][0]) and body["onset_mach"][0] == 2.8


def test_a_campaign_with_gradients_stores_them_and_keeps_old_hashes(client, tmp_path):
    """``solver.gradients``: the parts carry d_onset_d_<name> (NaN where there is no
    crossing), equal to the kernel's own; a config without it hashes as before the
    field existed, so older campaign directories still open."""
    from fem.flight.ascent.parameters import Parameters
    from fem.flight.definition.vehicle import default_vehicle
    from fem.flight.search.onset import onset_mach
    from workflows.campaigns.columns import GRADIENT_COLUMNS, result_columns

    config = small(samples=8, chunk=4, solver={"chunk": 4, "gradients": True})
    campaign = execute(create(config, tmp_path / "g"), client, progress=False)
    r = campaign.results().sort_values("sample")
    assert list(r.columns) == list(result_columns(True, test_modes=3))
    names = config.names
    direct = onset_mach(default_vehicle(), Parameters(**{n: r[n].to_numpy() for n in names}),
                        gradient=True)
    # the moved samples' trajectories are integrated in other batches (4 samples, not
    # 8): the integrator's tolerance (1e-10) over the step (1e-4) is ~1e-6 relative
    np.testing.assert_allclose(r[list(GRADIENT_COLUMNS)].to_numpy(), direct.gradient,
                               rtol=1e-5, equal_nan=True)
    defined = ~(r["censored"] | r["at_start"])
    assert (r[list(GRADIENT_COLUMNS)].notna().all(axis=1) == defined).all()
    assert "gradients" not in small().normalised()["solver"]
    # a stored config from before test_article records none and hashes as it did
    from workflows.campaigns.stiffness_field import stored_form

    before = {k: v for k, v in small().normalised().items() if k != "test_article"}
    old = validate(CampaignConfig, stored_form(before))
    assert old.test_article is None and old.normalised() == before
    assert config.normalised()["solver"]["gradients"] is True


def test_campaign_config_carries_the_model_form():
    config = small(model="consistent-loads")
    assert config.model.preset == "consistent-loads"
    assert config.normalised()["model"]["preset"] == "consistent-loads"
    assert small().model is None  # the vehicle file's own


@pytest.mark.parametrize(("samples", "chunk"), [(17, 4), (1, 4), (5, 4)])
def test_campaigns_of_awkward_sizes_hold_every_sample_once(tmp_path, client, samples, chunk):
    """Sample counts that do not divide by the chunk (a last short chunk), one sample,
    chunk + 1: every sample once, and each chunk's rows what the task computes for its
    samples, row for row."""
    from workflows.campaigns.evaluate import evaluate_chunk

    campaign = execute(create(small(samples, chunk), tmp_path / "c"), client, progress=False)
    assert campaign.manifest["n_chunks"] == -(-samples // chunk)
    st = status(campaign.path)
    assert st.status == "complete" and not campaign.missing() and st.computed == samples
    assert st.errors == 0 and st.healthy
    results = campaign.results()
    assert results["sample"].tolist() == list(range(samples))
    settings, mach = campaign.config.task_settings()
    for i in range(campaign.manifest["n_chunks"]):
        rows = campaign.samples.iloc[campaign.chunk_rows(i)].reset_index(drop=True)
        expected = evaluate_chunk(campaign.vehicle, settings, mach, rows)
        stored = pd.read_parquet(campaign.part_path(i))
        pd.testing.assert_frame_equal(stored, expected)


def test_integrity_checks_refuse_changed_inputs_and_mixed_parts(tmp_path, client):
    campaign = execute(create(small(8, 4), tmp_path / "c"), client, progress=False)
    path = campaign.path
    # a changed vehicle.yaml
    original = (path / "vehicle.yaml").read_text()
    (path / "vehicle.yaml").write_text(original.replace("port_area: 0.5", "port_area: 0.6"))
    with pytest.raises(StorageError, match=r"config\.yaml or vehicle\.yaml changed"):
        open_campaign(path)
    (path / "vehicle.yaml").write_text(original)
    # a changed samples.parquet (one value)
    original = (path / "samples.parquet").read_bytes()
    samples = pd.read_parquet(path / "samples.parquet")
    samples.loc[3, "stiffness_scale"] *= 1.01
    samples.to_parquet(path / "samples.parquet", index=False)
    with pytest.raises(StorageError, match=r"samples\.parquet is missing or changed"):
        open_campaign(path)
    (path / "samples.parquet").write_bytes(original)
    assert open_campaign(path).results()["sample"].tolist() == list(range(8))
    # mixed parts: chunk 1's rows stored as chunk 0
    (path / "results" / "part-00000.parquet").write_bytes(
        (path / "results" / "part-00001.parquet").read_bytes())
    with pytest.raises(StorageError, match=r"damaged result parts: part-00000\.parquet"):
        open_campaign(path).results()


def test_tasks_are_submitted_in_a_bounded_window(tmp_path, cluster, reference):
    """Issue 16: the submitting process never holds the whole campaign in flight (10^7
    samples were 625,000 tasks and 4.2 GB before a result); at most 4 chunks per worker
    are submitted and not yet written, and the results are the same."""
    from distributed import Client

    from workflows.campaigns.lifecycle import WINDOW_PER_WORKER

    with Client(cluster) as c:
        workers = len(c.scheduler_info()["workers"])
        submitted, written = [], []
        real_submit = c.submit

        def counting_submit(*args, **kwargs):
            submitted.append(len(submitted) - len(written))  # in flight before this one
            return real_submit(*args, **kwargs)

        c.submit = counting_submit
        execute(create(small(16, 1), tmp_path / "w"), c, progress=False,
                on_chunk=lambda i: written.append(i))
    assert len(submitted) == 16 and max(submitted) <= WINDOW_PER_WORKER * workers
    got = sorted_results(tmp_path / "w")
    assert got["sample"].tolist() == reference["sample"].tolist()
    # one sample per chunk here, four in the reference: the trajectories' batches differ,
    # which moves onsets at the integrator's tolerance (1e-10) times the secant's gain
    np.testing.assert_allclose(got["onset_mach"], reference["onset_mach"], rtol=0, atol=1e-7)
