"""The main job on the built-in default: campaign, surrogate, report, headline numbers.

``lvstab demo`` is this function with a progress log on standard error. An existing
directory holding the same campaign is continued (its missing chunks computed, then
the surrogate trained and the report written again); one that is complete, with its
surrogate and report, is only read back (the same campaign and seeds give the same
model and report: nothing to recompute). One holding another campaign is refused.
"""

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from lvstab.errors import InputError


@dataclass(frozen=True)
class DemoResult:
    """Where the report is, and its ``summary.json`` (every number it shows)."""

    report: Path
    summary: dict

    def as_dict(self) -> dict:
        s = self.summary
        mc, rel, nominal = s["campaign"], s["reliability"], s["nominal"]
        return {"report": str(self.report), "p_failure": mc["p_failure"],
                "p_failure_ci": mc["p_failure_ci"], "p_failure_surrogate": rel["p_failure"],
                "p_failure_surrogate_ci": rel["p_failure_ci"],
                "nominal_onset": nominal["onset_mach"],
                "surrogate_rmse": s["surrogate"]["rmse"], "model": s["model"],
                "model_forms": s["model_forms"], "rare_events": s["rare_events"]}

    def headline(self) -> list[str]:
        """The lines ``lvstab demo`` prints."""
        s = self.summary
        mc, rel, nominal, sur = s["campaign"], s["reliability"], s["nominal"], s["surrogate"]
        q = mc["onset_quantiles"]
        forms = "; ".join(f"{r['model']} " + ("none" if r["onset"]["censored"] else
                                              f"{r['onset']['mach']:.4f}")
                          for r in s["model_forms"])
        return [
            f"report: {self.report}",
            f"  P(onset < {mc['m_req']:g})  Monte Carlo {mc['p_failure']:.4f} "
            f"[{mc['p_failure_ci'][0]:.4f}, {mc['p_failure_ci'][1]:.4f}] ({mc['n']} FE runs); "
            f"surrogate-assisted {rel['p_failure']:.4f} "
            f"[{rel['p_failure_ci'][0]:.4f}, {rel['p_failure_ci'][1]:.4f}]",
            f"  onset Mach: median {q['q50']['value']:.4f}, 5 % below {q['q05']['value']:.4f}; "
            f"nominal vehicle {nominal['onset_mach']:.4f} ({nominal['type']})",
            f"  surrogate test RMSE {sur['rmse']:.2e} Mach, coverage {sur['coverage95']:.3f}; "
            f"most influential: {s['sobol_ranking'][0]}",
            f"  model form {s['model']['name']}; nominal onset under each preset: {forms}",
            *self._rare_events(),
        ]

    def _rare_events(self) -> list[str]:
        r = self.summary["rare_events"]
        if not r["converged"]:
            return [f"  rare events: {r['message']}"]
        form, _, is_ = r["methods"]
        return [f"  rare events: FORM beta {r['beta']:.3f} (P {form['p_failure']:.4f}, "
                f"{form['n_fe']} FE onsets); importance sampling {is_['p_failure']:.4f} "
                f"[{is_['ci'][0]:.4f}, {is_['ci'][1]:.4f}] ({is_['n_fe']} FE onsets)"]


def run_demo(out: str | Path = "runs/default", *, samples: int | None = None,
             workers: int = 2, log: Callable[[str], None] = lambda line: None) -> DemoResult:
    """Run (or continue) the default campaign in ``out``, train the surrogate, write the
    report; ``log`` receives one line per stage."""
    from workflows.campaigns.cluster import dask_client
    from workflows.campaigns.config import default_campaign, with_overrides
    from workflows.campaigns.lifecycle import create, execute, open_campaign
    from workflows.reports.campaign_report import build
    from workflows.studies.surrogate_jobs import train_campaign

    out = Path(out)
    config = with_overrides(default_campaign(), samples=samples)
    page = out / "report" / "index.html"
    existing = (out / "manifest.json").is_file()
    if existing:
        campaign = open_campaign(out)
        if campaign.config.normalised() != config.normalised():
            raise InputError(f"--out: {out} holds another campaign; choose another --out")
        if not campaign.missing() and _done(out, page):
            log(f"lvstab demo: {out} is complete with its surrogate and report; "
                "nothing to recompute")
            return _result(page)
    with dask_client(workers=workers) as client:
        if existing:
            log(f"lvstab demo: continuing the campaign in {out}")
        else:
            log(f"lvstab demo: default campaign ({config.design.samples} samples, "
                f"{workers} local dask workers) -> {out}")
            campaign = create(config, out)
        execute(campaign, client)
        log("lvstab demo: training the surrogate")
        train_campaign(out)
        log("lvstab demo: reliability report (10^6 surrogate samples, FE-verified band)")
        page = build(out, client)
    return _result(page)


def _result(page: Path) -> DemoResult:
    return DemoResult(page, json.loads((page.parent / "summary.json").read_text()))


def _done(out: Path, page: Path) -> bool:
    """A report written after the campaign's last part and its surrogate's training."""
    from workflows.studies.surrogate_jobs import model_path

    summary, model = page.parent / "summary.json", model_path(out) / "metadata.json"
    parts = list((out / "results").glob("part-*.parquet"))
    if not (page.is_file() and summary.is_file() and model.is_file() and parts):
        return False
    written = min(page.stat().st_mtime, summary.stat().st_mtime)
    return written >= max(model.stat().st_mtime, *(q.stat().st_mtime for q in parts))
