"""Campaigns over vehicle quantities by path and over a stiffness random field: the
config, bad input, the known answers of the field, and a campaign that runs, resumes
and reports."""

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from scipy import stats

from fem.flight.ascent.parameters import Parameters
from fem.flight.ascent.variants import Variants
from fem.flight.definition.spec import default_vehicle_spec
from fem.flight.definition.vehicle import default_vehicle
from fem.flight.search.onset import onset_mach
from lvstab.errors import InputError
from lvstab.schema import validate
from tests.workflows.refusals import assert_refused
from workflows.campaigns.config import CampaignConfig, default_campaign
from workflows.campaigns.stiffness_field import StiffnessField, stiffness_expansion

ROOT = Path(__file__).parents[2]
STAGE = "segments/stage 1/E_over_rho"
PAYLOAD = "segments/payload bay/mass_per_length"
CAMPAIGN = f"""\
parameters:
  stiffness_scale: {{dist: normal, mean: 1.0, std: 0.05}}
  {STAGE}: {{dist: normal, mean: 1.0, std: 0.08, scale: true}}
  {PAYLOAD}: {{dist: uniform, low: 560.0, high: 700.0}}
fields:
  stiffness: {{std: 0.05, correlation_length: 10.0, kernel: exponential}}
design: {{method: lhs, samples: 24, seed: 11}}
solver: {{chunk: 8}}
"""

# Its module-scoped fixtures are built once: every test of the module on one xdist worker.
pytestmark = pytest.mark.xdist_group("vehicle-inputs")


def config(text: str = CAMPAIGN) -> CampaignConfig:
    return validate(CampaignConfig, yaml.safe_load(text))


def test_paths_scale_and_fields_round_trip_and_old_configs_keep_their_form():
    c = config().bound(default_vehicle_spec().model_dump(mode="json"))
    # 95 % of the exponential field's variance on this mesh (the element integrals)
    assert c.field.terms == 18
    assert c.names[:3] == ["stiffness_scale", STAGE, PAYLOAD]
    assert c.names[3:] == [f"fields/stiffness/{k}" for k in range(1, 19)]
    assert c.extra_inputs == c.names[1:] and c.space.dimension == 21
    data = c.normalised()
    assert data["parameters"][STAGE]["scale"] is True and "scale" not in data["parameters"][PAYLOAD]
    assert "scaled" not in data
    again = validate(CampaignConfig, data)
    assert again == c and again.digest({"v": 1}) == c.digest({"v": 1})
    # terms given: kept, and the expansion is cut there
    data["fields"]["stiffness"]["terms"] = 8
    eight = validate(CampaignConfig, data).bound(default_vehicle_spec().model_dump(mode="json"))
    kl = stiffness_expansion(eight.field, default_vehicle_spec())
    assert eight.field.terms == kl.terms == 8 and kl.retained_share < 0.95
    # a field stored before the quadrature key: read as the centres it was expanded on,
    # hashed as it was; a new file gets the element integrals
    from workflows.campaigns.stiffness_field import stored_form

    legacy = yaml.safe_load(CAMPAIGN)
    old_field = validate(CampaignConfig, stored_form(legacy))
    assert old_field.field.quadrature == "centres"
    assert old_field.normalised()["fields"]["stiffness"] == {
        **legacy["fields"]["stiffness"], "variance_share": 0.95, "terms": None}
    assert validate(CampaignConfig, legacy).field.quadrature == "elements"
    # a campaign without paths or fields stores exactly what it stored before
    old = default_campaign().normalised()
    assert "fields" not in old and "scaled" not in old
    assert default_campaign().task_settings()[0].variants is None


@pytest.mark.parametrize(("edit", "message"), [
    (lambda d: d["parameters"].update({"segments/stage 3/E_over_rho": {
        "dist": "normal", "mean": 1.0, "std": 0.1, "scale": True}}),
     "parameters: segments/stage 3/E_over_rho: no such numeric field in the vehicle file; "
     "nearest: segments/stage 2/E_over_rho"),
    (lambda d: d["parameters"].update({"segments/stage 2/name": {
        "dist": "normal", "mean": 1.0, "std": 0.1}}), "not a numeric field of the vehicle file"),
    (lambda d: d["parameters"].update({"segments/stage 2/elements": {
        "dist": "normal", "mean": 25, "std": 1}}), "element counts change the mesh"),
    (lambda d: d["parameters"]["stiffness_scale"].update(scale=True),
     "parameters.stiffness_scale.scale: only for vehicle paths"),
    (lambda d: d["fields"]["stiffness"].update(kernel="matern"),
     "fields.stiffness.kernel: Input should be 'exponential' or 'squared_exponential'"),
    (lambda d: d["fields"]["stiffness"].update(std=-1),
     "fields.stiffness.std: Input should be greater than 0"),
    (lambda d: (d.pop("parameters"), d.pop("fields")),
     "parameters: at least one uncertain input is needed (a parameter, or a stiffness "
     "field under fields.stiffness)"),
])
def test_bad_inputs_get_one_line_exit_2_and_no_directory(tmp_path, edit, message):
    data = yaml.safe_load(CAMPAIGN)
    edit(data)
    assert_refused(tmp_path, data, message)


def test_a_long_correlation_is_a_scalar_lognormal_stiffness_scale():
    """Correlation length 1e4 m on the 40 m vehicle: one term, and the field of
    coefficient ``xi`` is ``stiffness_scale = exp(std xi)`` (the term is constant to
    1e-3 relative: onsets within 2e-4 Mach, the sensitivity 1.45 times 1e-4 of the
    log-stiffness)."""
    spec = default_vehicle_spec()
    kl = stiffness_expansion(StiffnessField(std=0.05, correlation_length=1e4), spec)
    assert kl.terms == 1
    xi = np.array([-2.0, 1.5])
    log = kl.field(xi[:, None])
    field = onset_mach(default_vehicle(), Parameters(variants=Variants(log_stiffness=log)))
    scalar = onset_mach(default_vehicle(), Parameters(stiffness_scale=np.exp(0.05 * xi)))
    np.testing.assert_allclose(field.mach, scalar.mach, atol=2e-4)


def test_a_short_correlation_shrinks_the_onset_variance_as_the_theory_says():
    """First order, ``Var M* = sigma^2 s^T R s`` with ``s_e = dM*/dlog EI_e`` (the
    kernel's gradient along each element's log-stiffness; they sum to
    ``dM*/dstiffness_scale``) and ``R`` the field's correlation at the element
    centres: a 1 m correlation averages over the vehicle and its onset spread is a
    third of the 10^4 m one's. Monte Carlo on 48 samples of the 1 m field agrees with
    the truncated expansion's first-order variance within the chi-square 99.9 %
    interval of a sample variance."""
    v = default_vehicle()
    n = v.mesh.n_elem
    o = onset_mach(v, Parameters(variants=Variants(directions={
        f"element {e}": np.eye(n)[e] for e in range(n)})), gradient=True)
    s = o.gradient[0, 5:]
    assert s.sum() == pytest.approx(o.gradient[0, 0], rel=1e-4)
    sigma, x = 0.1, v.element_centres
    R = lambda length: np.exp(-np.abs(x[:, None] - x[None, :]) / length)  # noqa: E731
    short, long = (sigma * np.sqrt(s @ R(ell) @ s) for ell in (1.0, 1e4))
    assert short < 0.4 * long and long == pytest.approx(sigma * s.sum(), rel=1e-3)
    kl = stiffness_expansion(StiffnessField(std=sigma, correlation_length=1.0),
                             default_vehicle_spec())
    truncated = np.sqrt(np.sum(((s @ kl.modes) * sigma) ** 2 * kl.eigenvalues))
    xi = np.random.default_rng(3).standard_normal((48, kl.terms))
    mc = onset_mach(v, Parameters(variants=Variants(log_stiffness=kl.field(xi)))).mach
    ratio = np.var(mc, ddof=1) / truncated**2
    low, high = stats.chi2.ppf([0.0005, 0.9995], 47) / 47
    assert low < ratio < high, (ratio, low, high)
    assert truncated < short  # truncation keeps less than all of the variance


@pytest.fixture(scope="module")
def campaign(cluster, tmp_path_factory):
    from distributed import Client

    from workflows.campaigns.lifecycle import create, execute

    out = tmp_path_factory.mktemp("vi") / "campaign"
    with Client(cluster) as c:
        return execute(create(config(), out), c, progress=False)


def test_a_campaign_over_a_segment_payload_and_field_runs(campaign):
    r = campaign.results().sort_values("sample").reset_index(drop=True)
    c = campaign.config
    assert c.field.terms == 18 and len(r) == 24 and (r["status"] == "ok").all()
    extra = c.extra_inputs
    assert list(r.columns[1:6 + len(extra)]) == ["stiffness_scale", "normal_force_scale",
                                                 "nose_drag_scale", "friction_scale",
                                                 "chamber_pressure", *extra]
    np.testing.assert_array_equal(r[extra].to_numpy(), campaign.samples[extra].to_numpy())
    # sample 0 by hand: its vehicle file written, its field from the expansion
    row = campaign.samples.iloc[0]
    spec = default_vehicle_spec().model_dump()
    seg = {s["name"]: s for s in spec["segments"]}
    seg["stage 1"]["E_over_rho"] *= row[STAGE]
    seg["payload bay"]["mass_per_length"] = row[PAYLOAD]
    from fem.flight.definition.spec import VehicleSpec
    from fem.flight.definition.vehicle import Vehicle

    own = Vehicle(VehicleSpec.model_validate(spec))
    kl = stiffness_expansion(c.field, own.spec)
    xi = row[c.field_names].to_numpy(dtype=float)
    log = 0.05 * (kl.modes @ (np.sqrt(kl.eigenvalues) * xi))
    alone = onset_mach(own, Parameters(stiffness_scale=row["stiffness_scale"],
                                       variants=Variants(log_stiffness=log[None])))
    assert r["onset_mach"][0] == pytest.approx(alone.mach[0], abs=1e-6)


def test_a_campaign_of_a_field_alone_runs(cluster, tmp_path):
    """No ``parameters:``, a field: an uncertain input like any other. The five named
    parameters stay at their nominal values, the coefficients are the inputs, and a
    sample's onset is its own field's, analysed alone."""
    from distributed import Client

    from workflows.campaigns.lifecycle import create, execute

    data = {"fields": {"stiffness": {"std": 0.05, "correlation_length": 20.0}},
            "design": {"method": "lhs", "samples": 6, "seed": 5}}
    with Client(cluster) as c:
        run = execute(create(validate(CampaignConfig, data), tmp_path / "f"), c,
                      progress=False)
    r = run.results().sort_values("sample").reset_index(drop=True)
    assert run.config.names == run.config.field_names and (r["status"] == "ok").all()
    assert (r["stiffness_scale"] == 1.0).all() and r["onset_mach"].nunique() == 6
    kl = stiffness_expansion(run.config.field, default_vehicle_spec())
    xi = r[run.config.field_names].to_numpy(dtype=float)[:1]
    alone = onset_mach(default_vehicle(), Parameters(variants=Variants(log_stiffness=kl.field(xi))))
    assert r["onset_mach"][0] == pytest.approx(alone.mach[0], abs=1e-6)


def test_the_campaign_resumes_to_the_same_results(campaign, tmp_path):
    import shutil

    from workflows.campaigns.lifecycle import open_campaign, resume

    before = campaign.results().sort_values("sample").reset_index(drop=True)
    copy = tmp_path / "copy"
    shutil.copytree(campaign.path, copy)
    (copy / "results" / "part-00001.parquet").unlink()
    assert open_campaign(copy).missing() == [1]
    after = resume(copy, workers=1, progress=False).results()
    pd.testing.assert_frame_equal(after.sort_values("sample").reset_index(drop=True), before)


@pytest.mark.slow  # its minute in `make test-slow`: the suite stays within 10 minutes
def test_the_report_shows_the_field_and_its_sensitivity(campaign, tmp_path):
    import shutil

    from workflows.campaigns.cluster import dask_client
    from workflows.reports.campaign_report import build

    copy = tmp_path / "report"
    shutil.copytree(campaign.path, copy)
    with dask_client(workers=2) as client:
        # the rare events (FE FORM, SORM, IS in 23 inputs: most of the cost) are the
        # default report's, tested there; here the page says they were left out
        page = build(copy, client, n_surrogate=100_000, max_verify=8, sweep_points=40,
                     rare=False)
    s = json.loads((page.parent / "summary.json").read_text())
    assert s["rare_events"]["computed"] is False
    f = s["field"]
    assert f["terms"] == 18 and f["kernel"] == "exponential"
    assert f["retained_share"] >= 0.95 and f["ranking"][0].startswith("fields/stiffness/")
    names = campaign.config.field_names
    assert f["S1_sum"] == pytest.approx(sum(s["sobol"][n]["S1"] for n in names))
    assert set(names) <= set(s["sobol"])  # every coefficient's indices
    text = page.read_text()
    assert "<h2>Stiffness field</h2>" in text and 'src="stiffness-field.png"' in text
    assert "Rare events: not computed in this report (--no-rare-events)" in text
    assert 'src="importance.png"' not in text
    assert (page.parent / "stiffness-field.png").stat().st_size > 10_000
    with pytest.raises(InputError, match="bind the config"):  # unbound: no silent guess
        _ = config().names
