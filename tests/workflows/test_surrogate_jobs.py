"""The surrogate's jobs on campaign directories (workflows.studies.surrogate_jobs), at the
library level: reproducible training, FE verification runs stored as campaigns,
the plain estimate, refusals. The commands over them: test_cli_surrogate.py."""

import shutil

import numpy as np
import pytest

from lvstab.errors import InputError
from tests.workflows.test_lifecycle import small
from workflows.campaigns.cluster import local_cluster
from workflows.campaigns.lifecycle import create, execute, open_campaign, summary
from workflows.studies.surrogate_jobs import (
    all_results,
    fe_onsets,
    plain_estimate,
    refine,
    rounds,
    train_campaign,
)

# Its module-scoped fixtures are built once: every test of the module on one xdist worker.
pytestmark = pytest.mark.xdist_group("surrogate-jobs")


@pytest.fixture(scope="module")
def client():
    from distributed import Client
    with local_cluster(2) as cluster, Client(cluster) as c:
        yield c


@pytest.fixture(scope="module")
def campaign(client, tmp_path_factory):
    out = tmp_path_factory.mktemp("jobs") / "c"
    return execute(create(small(samples=48, chunk=12), out), client, progress=False)


def test_training_is_reproducible_from_the_campaign_directory_alone(campaign, tmp_path):
    """The split and initial weights come from the campaign's ``train`` stream: a copy
    of the directory trains to the same weights, bit for bit."""
    copy = tmp_path / "copy"
    shutil.copytree(campaign.path, copy, ignore=shutil.ignore_patterns("surrogate"))
    first, a = train_campaign(campaign.path, tmp_path / "a")
    second, b = train_campaign(copy, tmp_path / "b")
    assert (a / "weights.npz").read_bytes() == (b / "weights.npz").read_bytes()
    assert first.test.as_dict() == second.test.as_dict()


@pytest.mark.slow  # its minute in `make test-slow`: the suite stays within 10 minutes
def test_another_root_seed_gives_another_training_split(campaign, tmp_path, client):
    other = execute(create(small(samples=48, chunk=12, design={
        "method": "lhs", "samples": 48, "seed": 7}), tmp_path / "other"), client,
        progress=False)
    _, a = train_campaign(campaign.path, tmp_path / "a")
    _, b = train_campaign(other.path, tmp_path / "b")
    assert (a / "weights.npz").read_bytes() != (b / "weights.npz").read_bytes()


def test_fe_onsets_reproduce_the_campaigns_runs_and_are_stored(campaign, client):
    """Verification runs are a campaign of their own: the campaign's first samples,
    run again there, give the campaign's onsets (censored: +inf); asked again, the
    stored runs are read, not recomputed."""
    r = campaign.results().sort_values("sample").head(5)
    x = r[campaign.config.names].to_numpy()
    onsets = fe_onsets(campaign, "check", x, client)
    expected = np.where(r["censored"], np.inf, r["onset_mach"].to_numpy(float))
    # Another batch (5 samples, not the campaign's 12) changes the batched eigensolver's
    # round-off; the secant step of the location passes it on at the 1e-9 level, far
    # inside the 1e-3 Mach bracket the onset is located in.
    np.testing.assert_allclose(onsets, expected, rtol=0, atol=1e-7)
    part = next((campaign.path / "check" / "results").glob("part-*.parquet"))
    stamp = part.stat().st_mtime_ns
    np.testing.assert_array_equal(fe_onsets(campaign, "check", x, client), onsets)
    assert part.stat().st_mtime_ns == stamp
    assert open_campaign(campaign.path / "check").config == campaign.config


def test_plain_estimate_agrees_with_the_campaign_summary(campaign):
    plain, s = plain_estimate(campaign), summary(campaign.path)
    assert (plain.n, plain.n_below) == (s.estimates.n, s.estimates.n_below)
    assert plain.p_failure_ci == pytest.approx(s.estimates.p_failure_ci)
    assert plain.as_dict()["failed"] == plain.n_below  # the old key, one version


def test_refinement_rounds_are_read_in_order_with_the_campaign(campaign, tmp_path, client):
    base = tmp_path / "c"
    shutil.copytree(campaign.path, base)
    c = open_campaign(base)
    x = c.results()[c.config.names].to_numpy()[:2]
    for k in (1, 0):  # made out of order; read in order
        fe_onsets(c, f"refine/round-{k:03d}", x, client)
    assert [p.name for p in rounds(base)] == ["round-000", "round-001"]
    assert len(all_results(c)) == len(c.results()) + 4


def test_refusals(campaign, tmp_path):
    with pytest.raises(InputError, match="budget"):
        refine(campaign.path, 0, client=None)
    unfinished = create(small(samples=8, chunk=4), tmp_path / "u")
    with pytest.raises(InputError, match="incomplete"):
        train_campaign(unfinished.path)


def test_train_refuses_an_unusable_out_before_training(campaign, tmp_path):
    """Issue 16, point 7: a non-empty directory that is not a model is never written
    into (``/`` as root would be), and an unusable target is found before training."""
    import time

    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    dangling = tmp_path / "dangling"
    dangling.symlink_to(tmp_path / "nowhere" / "x")
    a_file = tmp_path / "file"
    a_file.write_text("x")
    for out, message in ((other, "is not empty and is not an lvstab surrogate"),
                         (dangling, "dangling symbolic link"),
                         (a_file / "model", "cannot write"),
                         (tmp_path / ("n" * 300), "cannot write")):  # over NAME_MAX
        start = time.perf_counter()
        with pytest.raises(InputError, match=message):
            train_campaign(campaign.path, out)
        assert time.perf_counter() - start < 2  # before any training
    assert (other / "notes.txt").read_text() == "mine" and len(list(other.iterdir())) == 1
