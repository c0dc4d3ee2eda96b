"""Campaign directories that survive damage (issue 14): every kind of damage ends in a
clear one-line message and, after ``resume``, in results identical to an undamaged
run's; one writer at a time; a failing write leaves nothing partial."""

import json
import subprocess
import sys
import time

import pandas as pd
import pytest

from lvstab.errors import StorageError
from lvstab.storage import directory_lock
from tests.workflows.test_cli import lvstab
from tests.workflows.test_lifecycle import ROOT, security_file, small, sorted_results
from workflows.campaigns.lifecycle import create, execute, open_campaign, resume

# Its module-scoped fixtures are built once: every test of the module on one xdist worker.
pytestmark = pytest.mark.xdist_group("integrity")


@pytest.fixture(scope="module")
def undamaged(cluster, tmp_path_factory):
    """A complete small campaign (12 samples, 3 parts) and its results."""
    from distributed import Client
    out = tmp_path_factory.mktemp("ok") / "campaign"
    with Client(cluster) as c:
        execute(create(small(12, 4), out), c, progress=False)
    return out, sorted_results(out)


@pytest.fixture(scope="module")
def remote(cluster, tmp_path_factory) -> list[str]:
    """``--scheduler`` and ``--security`` of the module's cluster: the repairs resume on
    it (the local cluster's own start, seconds each, is tested in test_campaign)."""
    folder = tmp_path_factory.mktemp("tls")
    return ["--scheduler", cluster.scheduler_address,
            "--security", str(security_file(cluster, folder))]


def copy(undamaged, tmp_path):
    import shutil
    out = tmp_path / "c"
    shutil.copytree(undamaged[0], out)
    return out


def truncate(part):
    part.write_bytes(part.read_bytes()[:100])  # what a full disk or a bad copy leaves


def flip_byte(part):
    data = bytearray(part.read_bytes())
    data[len(data) // 2] ^= 0x01
    part.write_bytes(bytes(data))


def wrong_schema(part):
    frame = pd.read_parquet(part)
    frame.drop(columns=["rigid_type"]).to_parquet(part, index=False)


def other_campaigns_part(part):
    other = pd.read_parquet(part)
    other["onset_mach"] += 0.01  # a part of the same shape with another campaign's values
    other.to_parquet(part, index=False)


DAMAGE = {"truncated": truncate, "flipped byte": flip_byte, "wrong schema": wrong_schema,
          "another campaign's part": other_campaigns_part}


# each case builds and resumes a campaign (half a minute): two in the default suite, the
# other two (the same path through the code with another damage) in make test-slow
@pytest.mark.parametrize("damage", [
    pytest.param(name, marks=pytest.mark.slow) if name in ("flipped byte", "wrong schema")
    else name for name in DAMAGE])
def test_damaged_part_is_named_refused_and_repaired_by_resume(damage, undamaged, tmp_path, remote):
    out = copy(undamaged, tmp_path)
    part = out / "results" / "part-00001.parquet"
    DAMAGE[damage](part)
    status = lvstab("campaign", "status", str(out), "--json")
    assert status.returncode == 1
    assert json.loads(status.stdout)["damaged"] == ["part-00001.parquet"]
    summary = lvstab("campaign", "summary", str(out))
    assert summary.returncode == 2
    line = summary.stderr.strip()
    assert "\n" not in line and "part-00001.parquet" in line and "campaign resume" in line
    train = lvstab("surrogate", "train", str(out))
    assert train.returncode == 2 and "part-00001.parquet" in train.stderr
    repaired = lvstab("campaign", "resume", str(out), "--no-progress", *remote)
    assert repaired.returncode == 0, repaired.stderr
    kept = list((out / "results" / "damaged").iterdir())
    assert [p.name.split(".parquet")[0] for p in kept] == ["part-00001"]  # kept, not deleted
    pd.testing.assert_frame_equal(sorted_results(out), undamaged[1])
    assert lvstab("campaign", "status", str(out)).returncode == 0


def test_missing_part_is_listed_and_recomputed(undamaged, tmp_path, remote):
    out = copy(undamaged, tmp_path)
    (out / "results" / "part-00002.parquet").unlink()
    status = json.loads(lvstab("campaign", "status", str(out), "--json").stdout)
    assert status["missing"] == ["part-00002.parquet"] and status["status"] == "incomplete"
    assert lvstab("campaign", "resume", str(out), "--no-progress", *remote).returncode == 0
    pd.testing.assert_frame_equal(sorted_results(out), undamaged[1])


@pytest.mark.parametrize("manifest", ["missing", "garbage"])
def test_manifest_is_rebuilt_from_inputs_and_verified_parts(manifest, undamaged, tmp_path,
                                                             client, remote):
    """The parts whose content is this campaign's are kept (not recomputed); one that
    is not (truncated here) is set aside and recomputed."""
    out = copy(undamaged, tmp_path)
    if manifest == "missing":
        (out / "manifest.json").unlink()
    else:
        (out / "manifest.json").write_text("{not json")
    truncate(out / "results" / "part-00000.parquet")
    kept = (out / "results" / "part-00002.parquet").stat().st_mtime_ns
    refused = lvstab("campaign", "summary", str(out))
    assert refused.returncode == 2 and "campaign resume" in refused.stderr
    assert "rebuilds it" in refused.stderr
    repaired = resume(out, progress=False, scheduler=remote[1], security=remote[3])
    assert (out / "results" / "part-00002.parquet").stat().st_mtime_ns == kept
    assert len(list((out / "results" / "damaged").iterdir())) == 1
    pd.testing.assert_frame_equal(sorted_results(out), undamaged[1])
    assert repaired.manifest["created"].startswith("unknown (manifest rebuilt")


def test_a_manifest_without_its_inputs_is_refused_with_the_reason(undamaged, tmp_path):
    out = copy(undamaged, tmp_path)
    (out / "manifest.json").unlink()
    (out / "samples.parquet").write_bytes(b"not parquet")
    r = lvstab("campaign", "resume", str(out))
    assert r.returncode == 2
    assert "cannot be rebuilt" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def hold_lock(path):
    """Another process holding ``path``'s one-writer lock until killed."""
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time; from lvstab.storage import directory_lock\n"
         "with directory_lock(sys.argv[1]):\n    print('held', flush=True); time.sleep(60)",
         str(path)], stdout=subprocess.PIPE, text=True, cwd=ROOT)
    assert holder.stdout.readline().strip() == "held"
    return holder


def test_one_writer_at_a_time(undamaged, tmp_path, remote):
    """A second writer is refused at once with the holder's PID; readers go on; the
    lock dies with its holder."""
    out = copy(undamaged, tmp_path)
    (out / "results" / "part-00002.parquet").unlink()
    holder = hold_lock(out)
    try:
        start = time.perf_counter()
        second = lvstab("campaign", "resume", str(out))
        assert second.returncode == 2 and time.perf_counter() - start < 30  # at once
        assert f"PID {holder.pid}" in second.stderr and "writing this campaign" in second.stderr
        assert lvstab("campaign", "status", str(out)).returncode == 1  # readers need no lock
    finally:
        holder.kill()
        holder.wait()
    with directory_lock(out):  # the killed holder's lock is gone
        pass
    assert lvstab("campaign", "resume", str(out), "--no-progress", *remote).returncode == 0


def test_running_a_campaign_takes_the_lock(undamaged, tmp_path, client):
    """``execute`` (``campaign run``, the demo, resume's computing step) is a writer:
    while another process holds the lock it refuses before computing, and writes
    nothing."""
    out = copy(undamaged, tmp_path)
    (out / "results" / "part-00001.parquet").unlink()
    manifest = (out / "manifest.json").read_bytes()
    holder = hold_lock(out)
    try:
        with pytest.raises(StorageError, match=f"PID {holder.pid}"):
            execute(open_campaign(out), client, progress=False)
    finally:
        holder.kill()
        holder.wait()
    assert not (out / "results" / "part-00001.parquet").exists()
    assert (out / "manifest.json").read_bytes() == manifest


def add_a_comment(path):
    path.write_text(path.read_text() + "# an edit that changes no value\n")


@pytest.mark.parametrize(("name", "damage"), [("config.yaml", add_a_comment),
                                              ("vehicle.yaml", add_a_comment),
                                              ("samples.parquet", flip_byte)])
def test_a_changed_input_file_is_reported_by_status(name, damage, undamaged, tmp_path):
    """Every input beside the parts is checked by its digest: one changed byte, even one
    that changes no value, makes the campaign unhealthy and is named (exit code 1)."""
    from workflows.campaigns.manifest import status

    out = copy(undamaged, tmp_path)
    assert status(out).healthy
    damage(out / name)
    s = status(out)
    assert s.changed_inputs == [name] and not s.healthy
    r = lvstab("campaign", "status", str(out))
    assert r.returncode == 1 and f"  changed: {name}" in r.stdout

def test_a_failing_write_stops_the_run_leaves_nothing_partial_and_resume_completes(
        undamaged, tmp_path, client, monkeypatch, remote):
    from workflows.campaigns import lifecycle as campaign_module

    real = campaign_module.write_part
    calls = []

    def full_disk(path, frame):
        calls.append(path.name)
        if len(calls) == 2:  # the second part: the atomic writer's temporary file fails
            with campaign_module.atomic_path(path) as tmp:
                tmp.write_bytes(b"PAR1")  # a few bytes land, then the disk is full
                raise OSError(28, "No space left on device")
        real(path, frame)

    monkeypatch.setattr(campaign_module, "write_part", full_disk)
    out = tmp_path / "c"
    c = create(small(12, 4), out)
    with pytest.raises(StorageError) as info:
        execute(c, client, progress=False)
    message = str(info.value)
    assert calls[1] in message and "No space left on device" in message
    assert "campaign resume" in message and "\n" not in message
    names = sorted(p.name for p in (out / "results").iterdir())
    parts = [n for n in names if n.endswith(".parquet")]  # the first part to arrive
    assert len(parts) == 1 and names == [*parts, "records.jsonl"]  # nothing partial
    assert open_campaign(out).damaged() == {}
    monkeypatch.setattr(campaign_module, "write_part", real)
    assert lvstab("campaign", "resume", str(out), "--no-progress", *remote).returncode == 0
    pd.testing.assert_frame_equal(sorted_results(out), sorted_results(undamaged[0]))


def test_damaged_manifest_counts_are_refused_not_looped_over(undamaged, tmp_path, remote):
    """Issue 16: `n_chunks: 1e12` in an edited manifest hung `status`."""
    out = copy(undamaged, tmp_path)
    manifest = json.loads((out / "manifest.json").read_text())
    manifest["n_chunks"] = 10**12
    (out / "manifest.json").write_text(json.dumps(manifest))
    start = time.perf_counter()
    r = lvstab("campaign", "status", str(out))
    assert r.returncode == 2 and "manifest.json is damaged" in r.stderr
    assert time.perf_counter() - start < 10
    assert lvstab("campaign", "resume", str(out), "--no-progress", *remote).returncode == 0
    pd.testing.assert_frame_equal(sorted_results(out), undamaged[1])


def test_a_torn_record_counts_as_unverified_and_noting_a_part_leaves_the_manifest(
        undamaged, tmp_path, remote):
    """A writer killed while appending leaves a torn last line: that part is not
    verified and resume recomputes it. Noting a part appends one line and does not
    rewrite the manifest (its cost does not grow with the campaign)."""
    from workflows.campaigns.manifest import record_part

    out = copy(undamaged, tmp_path)
    log = out / "results" / "records.jsonl"
    lines = log.read_text().splitlines()
    log.write_text("\n".join(lines[:-1]) + "\n" + lines[-1][: len(lines[-1]) // 2])
    status = json.loads(lvstab("campaign", "status", str(out), "--json").stdout)
    assert len(status["unverified"]) == 1
    stamp = (out / "manifest.json").stat().st_mtime_ns
    record_part(out, 0, rows=4, first=0, last=3, errors=0)
    assert (out / "manifest.json").stat().st_mtime_ns == stamp
    assert lvstab("campaign", "resume", str(out), "--no-progress", *remote).returncode == 0
    pd.testing.assert_frame_equal(sorted_results(out), undamaged[1])
