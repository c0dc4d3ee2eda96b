"""The report's page machinery: the summary's values, how each number is shown, and the
template rendering whose one macro writes every number with its key (shared by the
open-loop report, :mod:`workflows.reports.campaign_report`, and the flight-control one,
:mod:`workflows.reports.control_report`)."""

import json

import jinja2


def inputs(campaign) -> dict:
    c, m = campaign.config, campaign.manifest
    return {"vehicle": campaign.vehicle["name"], "parameters":
            {k: v.model_dump() for k, v in c.parameters.items()},
            "correlation": c.correlation, "design": c.design.method, "samples": c.design.samples,
            "seed": c.design.seed, "mach": [c.mach.min, c.mach.max], "m_req": c.m_req,
            "solver": c.solver.model_dump(), "config_hash": m["config_hash"],
            "versions": m["versions"], "created": m["created"]}


def lookup(s: dict, key: str):
    value = s
    for part in key.split("."):
        value = value[int(part)] if isinstance(value, list) else value[part]
    return value


def fmt(key: str, value) -> str:
    """How a number with this summary key is shown (the tests use the same rule)."""
    last = key.split(".")[-1]
    if value is None:
        return "undefined"  # a number that does not exist (no run unstable, no crossover)
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, int):
        return f"{value:d}"
    if key.startswith("rare_events.methods.") and (last == "p_failure" or ".ci." in key):
        return f"{value:.3e}"  # probabilities that may be small
    if key.startswith(("campaign.p_failure", "reliability.p_")) or last in ("p_failure",):
        return f"{value:.4f}"
    if key.startswith(("sobol.", "rare_events.importance.")) or last in (
            "r2", "coverage95", "cov") or "shares" in key:
        return f"{value:.4f}" if last == "r2" else f"{value:.3f}"
    if last in ("rmse", "mae", "max_error", "rmse_quadratic", "rmse_gp"):
        return f"{value:.2e}"
    if abs(value) >= 1e5:
        return f"{value:.4g}"
    return f"{value:.4f}"


def render(s: dict, template: str = "report.html.j2") -> str:
    from markupsafe import Markup, escape

    # every template is HTML, whatever its file name says (``.html.j2``): escape all
    env = jinja2.Environment(loader=jinja2.PackageLoader("workflows.reports", "templates"),
                             autoescape=True, undefined=jinja2.StrictUndefined)

    def num(key: str) -> str:
        value = lookup(s, key)
        return Markup(f'<span class="num" data-key="{escape(key)}" '
                      f'data-value="{escape(json.dumps(value))}">'
                      f"{escape(fmt(key, value))}</span>")

    return env.get_template(template).render(s=s, num=num)
