"""Learning the stiffness from a modal test (workflows.studies.calibration): the conjugate case on
the finite element article, recovery of a moved segment over 40 synthetic tests,
identifiability, the sampler against reweighting, the pre-test library and the
posterior campaign, and the refusals."""

import json

import numpy as np
import pandas as pd
import pytest
import yaml

from fem.flight.definition.vehicle import default_vehicle
from lvstab.schema import validate
from tests.workflows.test_cli_control import refused
from uq.bayes import reweight
from workflows.campaigns.config import CampaignConfig, stiffness_inputs
from workflows.campaigns.directory import resolve_vehicle
from workflows.campaigns.modal_test import ModalTest, build_article, synthetic_test
from workflows.studies.calibration import calibrate, library
from workflows.studies.likelihood import Likelihood, StiffnessMap

pytestmark = pytest.mark.xdist_group("calibration")

STAGES = {"segments/stage 1/E_over_rho": {"dist": "lognormal", "mean": 1.0, "std": 0.08,
                                          "scale": True},
          "segments/stage 2/E_over_rho": {"dist": "lognormal", "mean": 1.0, "std": 0.08,
                                          "scale": True}}


def campaign(parameters: dict, **changes) -> CampaignConfig:
    data = {"vehicle": "default", "parameters": parameters,
            "design": {"method": "lhs", "samples": 16, "seed": 5}, "m_req": 0.9,
            "solver": {"chunk": 8}, **changes}
    config = validate(CampaignConfig, data)
    return config.bound(resolve_vehicle(config, None))


def moved(factor: float = 1.08):
    """The "true" article: stage 1's E/rho moved by ``factor``."""
    from fem.flight.ascent.variants import with_values

    v = default_vehicle()
    stage = next(s for s in v.spec.segments if s.name == "stage 1")
    return with_values(v, {"segments/stage 1/E_over_rho": stage.E_over_rho * factor})


def test_the_conjugate_case_on_the_finite_element_article(tmp_path):
    """One lognormal stiffness_scale, one measured frequency with a lognormal error: f is
    exactly f_1 sqrt(s) on the article (K linear in EI, M fixed), so the posterior of
    log s is normal in closed form; the sampler's mean and std of log s agree within
    three Monte Carlo standard errors (std / sqrt(ESS), std / sqrt(2 ESS))."""
    config = campaign({"stiffness_scale": {"dist": "lognormal", "mean": 1.0, "std": 0.05},
                       "chamber_pressure": {"dist": "normal", "mean": 7e6, "std": 2.45e5}})
    data = synthetic_test(default_vehicle(), modes=1, std_hz=0.05, seed=1, error="lognormal")
    data["modes"][0]["frequency_hz"] = 11.6
    test = validate(ModalTest, data)
    f1 = build_article(test, None).frequencies(np.zeros((1, 56)), 1)[0, 0]
    frozen = config.space.frozen[0]
    mu0, tau0 = np.log(frozen.kwds["scale"]), frozen.kwds["s"]
    sigma = 0.05 / 11.6
    precision = 1 / tau0**2 + 0.25 / sigma**2
    mean = (mu0 / tau0**2 + 0.5 * np.log(11.6 / f1) / sigma**2) / precision
    std = np.sqrt(1 / precision)
    result = calibrate(config, resolve_vehicle(config, None), test, tmp_path / "cal", seed=3,
                       target_ess=200)
    assert result["inputs"] == ["stiffness_scale"] and result["converged"]
    post = pd.read_parquet(tmp_path / "cal" / "posterior.parquet")
    t = np.log(post["stiffness_scale"].to_numpy())
    ess = result["ess"]["stiffness_scale"]
    assert ess >= 200 and result["rhat"]["stiffness_scale"] < 1.05
    assert abs(t.mean() - mean) < 3 * std / np.sqrt(ess)
    assert abs(t.std() - std) < 3 * std / np.sqrt(2 * ess)
    on_disk = json.loads((tmp_path / "cal" / "calibration.json").read_text())
    for key in ("inputs", "prior", "posterior", "ess", "rhat", "mac", "predictive"):
        assert key in on_disk
    q = on_disk["posterior"]["stiffness_scale"]
    assert q["q05"] < q["q50"] < q["q95"] and q["std"] < on_disk["prior"]["stiffness_scale"]["std"]
    assert not on_disk["mac"]["posterior_mean"][0]["ambiguous"]
    predicted = on_disk["predictive"]["posterior"][0]
    assert abs(predicted["z"]) < 3 and predicted["measurement_q05"] < 11.6 < \
        predicted["measurement_q95"]
    # a second calibration into the same directory is refused: nothing overwritten
    with pytest.raises(Exception, match="exists and is not empty"):
        calibrate(config, resolve_vehicle(config, None), test, tmp_path / "cal")


def test_pairing_by_mac_reports_what_is_ambiguous():
    """Measured shapes of modes 1 and 2 pair with model modes 1 and 2 (MAC near 1); the
    same measurement numbered the other way round is reported ambiguous (low MAC, best
    MAC on the other mode), not hidden."""
    from workflows.studies.likelihood import pairing

    config = campaign({"stiffness_scale": {"dist": "normal", "mean": 1.0, "std": 0.05}})
    stations = [0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0]
    data = synthetic_test(default_vehicle(), modes=2, std_hz=0.05, seed=2, stations=stations,
                          shape_std=0.02)
    test = validate(ModalTest, data)
    stiffness = StiffnessMap.of(config, default_vehicle())
    like = Likelihood(test, build_article(test, None), stiffness)
    rows = pairing(like, np.array([1.0]))
    assert [r["best_mode"] for r in rows] == [1, 2]
    assert all(r["mac"] > 0.95 and not r["ambiguous"] for r in rows)
    swapped = {**data, "shapes": {**data["shapes"], "values": {1: data["shapes"]["values"][2],
                                                              2: data["shapes"]["values"][1]}}}
    test = validate(ModalTest, swapped)
    rows = pairing(Likelihood(test, build_article(test, None), stiffness), np.array([1.0]))
    assert all(r["ambiguous"] and r["mac"] < 0.8 for r in rows)
    assert all(any("below 0.8" in reason for reason in r["reasons"]) for r in rows)
    assert [r["best_mode"] for r in rows] == [2, 1]
    # a measured shape's scale and sign are its own: the likelihood does not see them
    scaled = {**data, "shapes": {**data["shapes"], "values": {
        k: [-2.5 * v for v in row] for k, row in data["shapes"]["values"].items()}}}
    one = np.array([[1.03]])
    a = Likelihood(validate(ModalTest, data), build_article(test, None), stiffness)(one)[0]
    b = Likelihood(validate(ModalTest, scaled), build_article(test, None), stiffness)(one)[0]
    assert b == pytest.approx(a, rel=1e-10)
    # the shapes' likelihood prefers the right pairing
    right = Likelihood(validate(ModalTest, data), build_article(test, None), stiffness)
    assert right(np.array([[1.0]]))[0] > Likelihood(test, build_article(test, None),
                                                    stiffness)(np.array([[1.0]]))[0]


@pytest.fixture(scope="module")
def stages():
    """The two stages' E/rho (lognormal, 8 %) as the prior, the likelihood's pieces and
    4000 prior draws with their article frequencies (computed once)."""
    config = campaign(STAGES)
    vehicle = default_vehicle()
    space = config.space
    x = space.sample(4000, method="mc", seed=11)
    stiffness = StiffnessMap.of(config, vehicle)
    lm, ok = stiffness(x)
    assert ok.all()
    from fem.flight.studies.modal_survey import Article

    article = Article.of(vehicle)
    return config, stiffness, article, x, article.frequencies(lm, 2)


def test_a_moved_segment_is_recovered_over_40_synthetic_tests(stages):
    """Tests of the article with stage 1 stiffer by 8 %, two modes with noise 0.3 Hz
    (seed by seed): the posteriors (prior draws reweighted by each test's likelihood)
    put stage 1's true ratio inside their 90 % interval in 32..38 of 40 tests (the
    binomial(40, 0.9) band of about 95 %; 80 % to 97 % as the issue states)."""
    _, stiffness, article, x, f = stages
    truth = moved()
    inside = 0
    for seed in range(40):
        test = validate(ModalTest, synthetic_test(truth, modes=2, std_hz=0.3, seed=seed))
        w = reweight(Likelihood(test, article, stiffness).of_frequencies(f))
        assert w.ess > 100  # enough draws for a 90 % interval
        low, high = w.quantile(x[:, 0], [0.05, 0.95])
        inside += low <= 1.08 <= high
    assert 32 <= inside <= 38, inside


def test_a_direction_the_frequencies_cannot_see_keeps_its_prior():
    """A stiffness field of four coefficients, one measured mode: the frequency informs one
    combination of them (its gradient g in coefficient space); along g the posterior
    variance falls to the linear-Gaussian value 1 / (1 + |g|^2 / sigma^2), in the three
    directions orthogonal to g it stays at the prior's 1 (reweighted prior draws: within
    4 standard errors sqrt(2 / ESS) of a variance; along g within 25 %, the field's
    std 0.1 keeping log f nearly linear in it)."""
    config = campaign({}, fields={"stiffness": {"std": 0.1, "correlation_length": 10.0,
                                               "terms": 4}})
    names = stiffness_inputs(config)
    assert names == [f"fields/stiffness/{k}" for k in range(1, 5)]
    vehicle = default_vehicle()
    stiffness = StiffnessMap.of(config, vehicle)
    from fem.flight.studies.modal_survey import Article

    article = Article.of(vehicle)
    xi = np.random.default_rng(2).standard_normal((6000, 4))
    lm, _ = stiffness(xi)
    modes = article.modes(lm, 1)
    data = synthetic_test(vehicle, modes=1, std_hz=0.2, seed=4)
    data["modes"][0]["frequency_hz"] = 11.40  # above the nominal 11.34: the field must move
    like = Likelihood(validate(ModalTest, data), article, stiffness)
    w = reweight(like.of_frequencies(modes.frequency_hz))
    # the seen direction: d log f / d xi at the prior mean
    zero = article.modes(np.zeros((1, 56)), 1, derivatives=True)
    directions = np.stack([stiffness(np.eye(4)[[k]])[0][0] for k in range(4)])  # d log EI / dxi
    grad = directions @ zero.dlog_frequency[0, 0]
    a = np.linalg.norm(grad)
    g = grad / a
    sigma = 0.2 / 11.40
    linear_var = 1 / (1 + a**2 / sigma**2)
    linear_mean = linear_var * a * np.log(11.40 / zero.frequency_hz[0, 0]) / sigma**2
    basis = np.linalg.svd(np.eye(4) - np.outer(g, g))[0][:, :3]  # orthogonal to g
    assert w.ess > 1000
    along = w.std(xi @ g) ** 2
    across = w.std(xi @ basis) ** 2
    assert linear_var < 0.5 and abs(along / linear_var - 1) < 0.25, (along, linear_var)
    assert np.all(np.abs(across - 1.0) < 4 * np.sqrt(2 / w.ess)), across
    assert abs(w.mean(xi @ g) / linear_mean - 1) < 0.25


@pytest.fixture(scope="module")
def prior_campaign(tmp_path_factory, cluster):
    """A finished 16-sample campaign over both stages' E/rho and the chamber pressure."""
    from distributed import Client

    from workflows.campaigns.lifecycle import create, execute

    params = {**STAGES, "chamber_pressure": {"dist": "normal", "mean": 7e6, "std": 2.45e5}}
    config = campaign(params)
    out = tmp_path_factory.mktemp("prior") / "campaign"
    with Client(cluster) as c:
        return execute(create(config, out), c, progress=False)


@pytest.mark.slow  # a minute: the sampler on the FE article, a posterior campaign, its report
def test_the_sampler_agrees_with_reweighting_and_its_posterior_campaign_is_reported(
        stages, prior_campaign, cluster, tmp_path):
    """One synthetic test, two inputs: the ensemble sampler's posterior means against the
    reweighted prior draws', within three combined standard errors (std / sqrt(ESS)
    of each); then a campaign drawn from that posterior, whose report section puts its
    P(onset < M_req) beside the prior campaign's (each the plain count of its runs)."""
    from distributed import Client

    from workflows.campaigns.lifecycle import create, execute
    from workflows.reports.calibration_report import calibration_section

    _, stiffness, article, x, f = stages
    config = prior_campaign.config
    test = validate(ModalTest, synthetic_test(moved(), modes=2, std_hz=0.3, seed=100))
    w = reweight(Likelihood(test, article, stiffness).of_frequencies(f))
    result = calibrate(config, prior_campaign.vehicle, test, tmp_path / "cal", seed=9,
                       target_ess=300, library_dir=prior_campaign.path)
    names = stiffness_inputs(config)
    for j, name in enumerate(names):
        post = result["posterior"][name]
        se = np.hypot(post["std"] / np.sqrt(result["ess"][name]), w.std(x[:, j]) / np.sqrt(w.ess))
        assert abs(post["mean"] - w.mean(x[:, j])) < 3 * se, name
        assert post["std"] < 0.9 * config.space.std[j]  # the test informed it
    assert result["prior_campaign"] == str(prior_campaign.path.resolve())
    assert "ranking" in result["library"]
    data = config.normalised()
    data["design"] = {"method": "posterior", "path": str(tmp_path / "cal" / "posterior.parquet"),
                      "samples": 8, "seed": 1}
    with Client(cluster) as c:
        posterior = execute(create(validate(CampaignConfig, data), tmp_path / "post"), c,
                            progress=False)
    section = calibration_section(posterior, tmp_path)
    assert (tmp_path / "calibration-onsets.png").stat().st_size > 1000
    for key, campaign_ in (("prior", prior_campaign), ("posterior", posterior)):
        r = campaign_.results()
        below = int(((r["onset_mach"] < config.m_req) & ~r["censored"]).sum())
        assert section[key]["n"] == len(r) and section[key]["n_below"] == below
    assert [m["mode"] for m in section["modes"]] == [1, 2]
    assert section["ess"] == result["ess"]


def test_the_library_ranks_samples_and_reweights_only_when_the_weights_allow(prior_campaign,
                                                                          tmp_path):
    """Every sample's recorded test-article frequencies are its own article's; the library
    ranks the samples by misfit (the best first), refuses the reweighting below its
    effective-sample floor and gives it above."""
    from fem.flight.studies.modal_survey import Article

    results = prior_campaign.results().sort_values("sample")
    config = prior_campaign.config
    stiffness = StiffnessMap.of(config, default_vehicle())
    lm, _ = stiffness(results[config.names[:2]].to_numpy())
    direct = Article.of(default_vehicle()).frequencies(lm, 3)
    recorded = results[["test_frequency_1", "test_frequency_2", "test_frequency_3"]].to_numpy()
    np.testing.assert_allclose(recorded, direct, rtol=1e-9)
    sharp = validate(ModalTest, synthetic_test(moved(), modes=2, std_hz=0.05, seed=1))
    lib = library(prior_campaign.path, sharp)
    chi2 = [row["chi2"] for row in lib["ranking"]]
    assert chi2 == sorted(chi2) and len(chi2) == 10
    assert "refused" in lib and lib["ess"] < 50
    broad = validate(ModalTest, synthetic_test(moved(), modes=2, std_hz=2.0, seed=1))
    lib = library(prior_campaign.path, broad, floor=5)
    assert "refused" not in lib and lib["ess"] >= 5
    p = lib["probability"]
    assert p["posterior_interval"][0] <= p["posterior"] <= p["posterior_interval"][1]
    # another test article is refused: the campaign recorded the full, free-free one
    empty = validate(ModalTest, {**broad.model_dump(mode="json", exclude_none=True),
                                 "article": {"vehicle": "default", "propellant": "empty"}})
    with pytest.raises(Exception, match="test article"):
        library(prior_campaign.path, empty)


def test_a_campaign_samples_a_posterior(tmp_path):
    """``design: {method: posterior}``: the stiffness inputs are rows of the posterior file,
    the others drawn from their prior; the manifest records the file's hash."""
    from workflows.campaigns.lifecycle import create

    frame = pd.DataFrame({"segments/stage 1/E_over_rho": np.linspace(1.05, 1.1, 50),
                          "segments/stage 2/E_over_rho": np.linspace(0.95, 1.0, 50)})
    frame.to_parquet(tmp_path / "posterior.parquet")
    params = {**STAGES, "chamber_pressure": {"dist": "normal", "mean": 7e6, "std": 2.45e5}}
    data = {"vehicle": "default", "parameters": params, "m_req": 0.9,
            "design": {"method": "posterior", "path": "posterior.parquet", "samples": 400,
                       "seed": 1}}
    config = validate(CampaignConfig, data)
    made = create(config, tmp_path / "post", base=tmp_path)
    s = made.samples
    assert len(s) == 400
    assert np.isin(s["segments/stage 1/E_over_rho"], frame["segments/stage 1/E_over_rho"]).all()
    pc = s["chamber_pressure"]
    assert abs(pc.mean() - 7e6) < 4 * 2.45e5 / 20 and abs(pc.std() / 2.45e5 - 1) < 0.2
    assert made.manifest["posterior"]["sha256"]
    (tmp_path / "bad.parquet").write_bytes(b"not parquet")
    bad = validate(CampaignConfig, {**data, "design": {**data["design"], "path": "bad.parquet"}})
    with pytest.raises(Exception, match=r"design\.path"):
        create(bad, tmp_path / "bad", base=tmp_path)
    assert not (tmp_path / "bad").exists()


def write(path, data) -> str:
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return str(path)


def test_bad_input_is_refused_in_one_line_and_writes_nothing(tmp_path, capsys):
    good = synthetic_test(default_vehicle(), modes=2, std_hz=0.05, seed=0,
                          stations=[0.0, 20.0, 40.0])
    plain = {k: v for k, v in good.items() if k != "shapes"}
    camp = write(tmp_path / "c.yaml", {"parameters": {"stiffness_scale": {
        "dist": "normal", "mean": 1.0, "std": 0.05}}})
    cases = {
        "modes.1.mode": {**plain, "modes": [good["modes"][0], {**good["modes"][1], "mode": 0}]},
        "modes.0.std_hz": {**good, "modes": [{**good["modes"][0], "std_hz": 0.0}]},
        "modes.0.mode": {**plain, "modes": [{**good["modes"][0], "mode": 51}]},
        "article.vehicle": {**good, "article": {"vehicle": "missing.yaml"}},
        "shapes.stations": {**good, "shapes": {**good["shapes"], "stations": [0.0, 20.0, 99.0]}},
        "shapes.values": {**good, "shapes": {**good["shapes"], "values": {3: [1, 0, 1]}}},
        "article.propellant": {**good, "article": {"propellant": 1.5}},
    }
    for field, data in cases.items():
        err = refused(capsys, "calibrate", camp, "--test", write(tmp_path / "t.yaml", data),
                      "--out", str(tmp_path / "out"))
        assert field in err, (field, err)
        assert not (tmp_path / "out").exists()
    test = write(tmp_path / "t.yaml", good)
    no_stiffness = write(tmp_path / "n.yaml", {"parameters": {"chamber_pressure": {
        "dist": "normal", "mean": 7e6, "std": 2e5}}})
    err = refused(capsys, "calibrate", no_stiffness, "--test", test, "--out", str(tmp_path / "out"))
    assert "no stiffness input" in err and not (tmp_path / "out").exists()
    err = refused(capsys, "modal-test", "--std-hz", "-1", "--out", str(tmp_path / "m.yaml"))
    assert "--std-hz" in err and not (tmp_path / "m.yaml").exists()


@pytest.mark.slow
def test_a_moved_segment_is_recovered_by_the_sampler_over_40_synthetic_tests(tmp_path):
    """The recovery check with the product's own sampler (about 25 s a calibration, 16 min):
    stage 1's true ratio inside the 90 % posterior interval in 32..38 of 40 tests."""
    config = campaign(STAGES)
    vehicle = resolve_vehicle(config, None)
    truth = moved()
    inside = 0
    for seed in range(40):
        test = validate(ModalTest, synthetic_test(truth, modes=2, std_hz=0.3, seed=seed))
        r = calibrate(config, vehicle, test, tmp_path / str(seed), seed=seed, target_ess=200)
        q = r["posterior"]["segments/stage 1/E_over_rho"]
        inside += q["q05"] <= 1.08 <= q["q95"]
    assert 32 <= inside <= 38, inside


@pytest.mark.slow
def test_the_report_of_a_posterior_campaign_shows_prior_and_posterior(tmp_path):
    """Prior campaign, calibration with it as the library, posterior campaign, report: the
    page's modal-test section, every number on it the summary's."""
    from tests.workflows.test_campaign_report import parse, shown, value_at
    from workflows.campaigns.cluster import dask_client
    from workflows.campaigns.lifecycle import create, execute
    from workflows.reports.campaign_report import build

    params = {**STAGES, "chamber_pressure": {"dist": "normal", "mean": 7e6, "std": 2.45e5}}
    prior = campaign(params, design={"method": "lhs", "samples": 64, "seed": 5})
    test = validate(ModalTest, synthetic_test(moved(), modes=2, std_hz=0.1, seed=1))
    data = prior.normalised()
    data["design"] = {"method": "posterior", "samples": 64, "seed": 2,
                      "path": str(tmp_path / "cal" / "posterior.parquet")}
    with dask_client(workers=2) as client:
        prior_run = execute(create(prior, tmp_path / "prior"), client, progress=False)
        calibrate(prior, prior_run.vehicle, test, tmp_path / "cal", target_ess=200,
                  library_dir=prior_run.path)
        execute(create(validate(CampaignConfig, data), tmp_path / "post"), client,
                progress=False)
        page = build(tmp_path / "post", client, n_surrogate=20_000, max_verify=8,
                     sweep_points=30, rare=False)
    summary = json.loads((page.parent / "summary.json").read_text())
    p = parse(page)
    assert "calibration-onsets.png" in p.images
    assert "Modal test calibration" in page.read_text()
    keys = {k for k, _, _ in p.numbers}
    assert {"calibration.prior.p_failure", "calibration.posterior.p_failure",
            "calibration.modes.0.measured_hz"} <= keys
    for key, value, text in p.numbers:
        assert json.loads(value) == value_at(summary, key), key
        assert text == shown(key, value_at(summary, key)), key


def test_a_sample_without_a_vehicle_records_no_test_frequencies():
    """A negative stiffness scale (the onset's task stores the sample as failed): its
    test-article frequencies are NaN, the other samples' their own article's."""
    from fem.flight.ascent.parameters import Parameters
    from fem.flight.studies.modal_survey import Article
    from workflows.campaigns.evaluate import test_frequencies

    v = default_vehicle()
    f = test_frequencies(v, Parameters(stiffness_scale=np.array([1.0, -1.0, 1.1])),
                         {"propellant": "empty", "boundary": "free-free", "modes": 2})
    assert np.isnan(f[1]).all()
    direct = Article.of(v, 0.0).frequencies(np.log([[1.0], [1.1]]) * np.ones((1, 56)), 2)
    np.testing.assert_allclose(f[[0, 2]], direct, rtol=1e-12)
