"""The reliability report of a campaign: ``DIR/report/index.html`` and ``summary.json``.

Static and offline: one folder, PNG figures beside the page, no scripts or remote
resources. Every number on the page is rendered from ``summary.json`` through one
template macro that also writes the number's key and full value into the page, so
a test can check the page against the file number by number.
"""

import json
from pathlib import Path

import numpy as np

from fem.flight.ascent.parameters import Parameters
from fem.flight.definition.vehicle import Vehicle, VehicleSpec
from fem.flight.studies.sweep import mach_sweep, mode_shape, model_form_table
from lvstab.errors import InputError
from lvstab.jsonout import plain
from lvstab.storage import atomic_path, write_json
from surrogates.model import OnsetSurrogate
from uq.sensitivity import sobol_indices
from workflows.campaigns.columns import controlled
from workflows.campaigns.lifecycle import open_campaign, summary
from workflows.campaigns.seeds import stream
from workflows.reports import plots
from workflows.reports.calibration_report import calibration_section
from workflows.reports.page import inputs, render
from workflows.studies.rare_events import Study
from workflows.studies.surrogate_jobs import model_path, reliability, train_campaign


def conclusions(s: dict) -> list[dict]:
    """Sentences generated from the numbers: text pieces and summary keys."""
    mc, rel = s["campaign"], s["reliability"]
    parts = [
        {"text": "Over "}, {"key": "campaign.n"}, {"text": " finite element runs the "
         "probability that a flexible mode goes unstable below Mach "}, {"key": "campaign.m_req"},
        {"text": " is estimated at "}, {"key": "campaign.p_failure"},
        {"text": " (95 % interval "}, {"key": "campaign.p_failure_ci.0"}, {"text": " to "},
        {"key": "campaign.p_failure_ci.1"}, {"text": "); the surrogate-assisted estimate from "},
        {"key": "reliability.n"}, {"text": " samples, with "}, {"key": "reliability.verified"},
        {"text": " uncertain ones checked by the finite element model, is "},
        {"key": "reliability.p_failure"}, {"text": " (95 % interval "},
        {"key": "reliability.p_failure_ci.0"}, {"text": " to "},
        {"key": "reliability.p_failure_ci.1"}, {"text": "). The median onset is Mach "},
        {"key": "campaign.onset_quantiles.q50.value"},
        {"text": ", and 5 % of the runs go unstable below Mach "},
        {"key": "campaign.onset_quantiles.q05.value"}, {"text": ". The nominal vehicle's first "
         "bending mode starts to flutter at Mach "}, {"key": "nominal.onset_mach"},
        {"text": f". The largest share of the onset's variance comes from "
                 f"{s['sobol_ranking'][0]} (total Sobol index "},
        {"key": f"sobol.{s['sobol_ranking'][0]}.ST"}, {"text": ")."},
    ]
    parts += model_form_sentence(s)
    if mc["p_failure_ci"][1] < rel["p_failure_ci"][0] or rel["p_failure_ci"][1] < \
            mc["p_failure_ci"][0]:
        parts.append({"text": " The two estimates disagree beyond their intervals: check the "
                              "surrogate's domain and training runs."})
    else:
        parts.append({"text": " The two estimates agree within their intervals."})
    return parts


def model_form_sentence(s: dict) -> list[dict]:
    """The model form the probabilities rest on, and the nominal onset under the others."""
    parts = [{"text": f" These probabilities are computed under the model form "
                      f"'{s['model']['name']}'; the nominal vehicle's elastic onset under each "
                      "preset: "}]
    for i, row in enumerate(s["model_forms"]):
        parts.append({"text": ("" if i == 0 else ", ") + f"{row['model']} "})
        if row["onset"]["censored"]:
            parts += [{"text": "none up to Mach "}, {"key": f"model_forms.{i}.onset.mach"}]
        else:
            parts += [{"text": "Mach "}, {"key": f"model_forms.{i}.onset.mach"}]
    parts.append({"text": " (section 'Model form')."})
    return parts


RARE_METHODS = ("form", "sorm", "is")


def rare_events(campaign, model, client, out: Path) -> dict:
    """FORM (with the onset's gradients, started at the surrogate's design point), SORM
    and surrogate-assisted importance sampling at the campaign's ``m_req``, every FE
    onset counted; the importance factors' chart. A FORM search that does not converge
    is reported as such, not hidden."""
    from uq.rare_events import NotConverged

    study = Study(campaign.config, client, surrogate=model, vehicle=campaign.vehicle)
    try:
        rows = [study.run(method).as_dict() for method in RARE_METHODS]
    except NotConverged as exc:
        return {"converged": False, "message": str(exc)}
    first = rows[0]
    plots.importance_bars(first["importance"], out / "importance.png")
    return {"converged": True, "m_req": study.m_req, "beta": first["beta"],
            "design_point": first["design_point"], "importance": first["importance"],
            "curvatures": rows[1]["details"]["curvatures"], "methods": rows}


def build(path: str | Path, client, *, n_surrogate: int = 10**6, max_verify: int = 256,
          sweep_points: int = 111, rare: bool = True) -> Path:
    """Write ``DIR/report/``; train the surrogate first if the campaign has none.

    ``rare=False`` leaves the rare-event section out (its FE FORM, SORM and importance
    sampling are most of a report's cost when the inputs are many, a stiffness field's
    coefficients among them); the page says so and how to compute them.
    """
    campaign = open_campaign(path)
    if campaign.missing():
        raise InputError(f"{path}: the campaign is incomplete; resume it before reporting")
    out = campaign.path / "report"
    out.mkdir(exist_ok=True)
    if campaign.vehicle.get("kind") == "databook":  # a data book: its flight-control page
        from workflows.reports.control_report import build_book

        return build_book(campaign, out)
    if controlled(campaign.vehicle):  # the vehicle with its autopilot: its own page
        from workflows.reports.control_report import build_control

        return build_control(campaign, out)
    mpath = model_path(campaign.path)
    if not (mpath / "metadata.json").is_file() or "test_samples" not in json.loads(
            (mpath / "metadata.json").read_text()).get("metrics", {}):
        train_campaign(campaign.path)  # none yet, or one that does not record its test runs
    model = OnsetSurrogate.load(mpath)
    s = {"inputs": inputs(campaign), "campaign": summary(campaign.path).as_dict()}
    s["reliability"] = reliability(campaign.path, client, n=n_surrogate,
                                   max_verify=max_verify).as_dict()
    sobol = sobol_indices(model, campaign.config.space,
                          seed=stream(campaign.config.design.seed, "sobol"))
    s["sobol"], s["sobol_ranking"] = sobol.as_dict(), sobol.ranking()
    if rare:
        s["rare_events"] = rare_events(campaign, model, client, out)
    else:  # and no figure of an earlier report's left beside this one
        (out / "importance.png").unlink(missing_ok=True)
        s["rare_events"] = {"converged": False, "computed": False,
                            "message": "not computed in this report (--no-rare-events)"}
    metrics = model.metadata["metrics"]
    s["surrogate"] = {**metrics["test"], "rmse_quadratic": metrics["rmse_quadratic"],
                      "rmse_gp": metrics["rmse_gp"], "splits": metrics["splits"]}
    results = campaign.results().sort_values("sample")
    ok = results[results["status"] == "ok"]
    # figures
    plots.onset_distribution(ok["onset_mach"].to_numpy(), campaign.config.m_req,
                             out / "onset-distribution.png")
    plots.convergence_plot(s["campaign"]["convergence"], out / "convergence.png")
    scalars = [n for n in campaign.config.names if n not in campaign.config.field_names]
    plots.onset_against_parameters(ok, scalars, campaign.config.m_req,
                                   out / "onset-parameters.png")
    if campaign.config.field is not None:
        s["field"] = stiffness_field(campaign, s["sobol"], out / "stiffness-field.png")
    section = calibration_section(campaign, out)
    if section is not None:
        s["calibration"] = section
    plots.sobol_bars(s["sobol"], out / "sobol.png")
    test = ok[ok["sample"].isin(metrics["test_samples"]) & ~ok["censored"]]
    pred = model.predict(test)
    plots.parity(test["onset_mach"].to_numpy(), pred.mean, pred.std, out / "parity.png")
    vehicle = Vehicle(VehicleSpec.model_validate(campaign.vehicle)).with_model(
        campaign.config.model)
    s["model"] = vehicle.model.as_dict()
    s["model_forms"] = [row.as_dict() for row in model_form_table(
        vehicle, Parameters(), mach_min=campaign.config.mach.min,
        mach_max=campaign.config.mach.max)]
    sweep = mach_sweep(vehicle, Parameters(), mach_min=campaign.config.mach.min,
                       mach_max=campaign.config.mach.max, n_points=sweep_points)
    plots.root_locus(sweep, out / "root-locus.png", title="nominal vehicle")
    nominal = sweep.as_dict()["onset"]
    s["nominal"] = {"onset_mach": nominal["mach"], "type": nominal["type"],
                    "branch": nominal["branch"], "frequency": nominal["frequency"],
                    "censored": nominal["censored"]}
    if not nominal["censored"]:
        x, w, value = mode_shape(vehicle, Parameters(), nominal["mach"], nominal["frequency"])
        s["nominal"]["eigenvalue"] = [value.real, value.imag]
        plots.mode_shape_plot(x, w, f"critical mode at onset, Mach {nominal['mach']:.3f}: "
                                    f"lambda = {value.real:.3f} + {value.imag:.2f} i (1/s)",
                              out / "mode-shape.png")
    s["conclusions"] = conclusions(s)
    write_json(out / "summary.json", s)  # strict: it names a value with no JSON form
    s = plain(s)  # the page shows what summary.json holds: undefined numbers null
    html = render(s)
    with atomic_path(out / "index.html") as tmp:
        tmp.write_text(html)
    return out / "index.html"


def stiffness_field(campaign, sobol: dict, path: Path) -> dict:
    """The stiffness field's expansion, five of the campaign's realisations (plotted)
    and the onset's Sobol indices of its coefficients, each and summed."""
    from workflows.campaigns.stiffness_field import stiffness_expansion

    config = campaign.config
    f = config.field
    spec = VehicleSpec.model_validate(campaign.vehicle)
    kl = stiffness_expansion(f, spec)
    names = config.field_names
    xi = campaign.samples[names].to_numpy(dtype=float)[:5]
    plots.stiffness_field(kl.points, np.exp(kl.field(xi)), np.sqrt(kl.pointwise_variance()),
                          path)
    return {"kernel": f.kernel, "std": f.std, "correlation_length": f.correlation_length,
            "variance_share": f.variance_share, "terms": kl.terms,
            "retained_share": kl.retained_share, "renormalise": f.renormalise,
            "retained_pointwise_min": float(kl.retained_pointwise.min()),
            "retained_pointwise_max": float(kl.retained_pointwise.max()),
            "S1_sum": float(sum(sobol[n]["S1"] for n in names)),
            "ST_sum": float(sum(sobol[n]["ST"] for n in names)),
            "ranking": sorted(names, key=lambda n: -sobol[n]["ST"])[:5]}
