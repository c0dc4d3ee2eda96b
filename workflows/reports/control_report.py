"""The report of a campaign on a controlled vehicle (docs/control.md, docs/report.md):
the probability of each failure event with its interval, the distribution of every
margin's worst value against its requirement, the nominal vehicle's margins along
the trajectory, its Nichols chart at maximum dynamic pressure, the gyro placement
plot and the frequency-uncertainty rule beside the campaign's answer.

Every number on the page comes from ``summary.json`` through the report's one macro
(:func:`workflows.reports.page.render`), as on the open-loop report.
"""

from pathlib import Path

import numpy as np

from fem.flight.definition.vehicle import Vehicle, VehicleSpec
from fem.flight.studies.margin_studies import (
    frequency_rule,
    loop_response,
    station_sweep,
    vehicle_margins,
)
from lvstab.jsonout import plain
from lvstab.storage import atomic_path, write_json
from workflows.campaigns.columns import MARGIN_COLUMNS
from workflows.campaigns.lifecycle import summary
from workflows.reports import control_plots
from workflows.reports.page import inputs, render

POINTS = 40  # flight states of the nominal margins and the frequency rule
STATIONS = 21  # gyro stations of the placement sweep, nose to tail


def build_control(campaign, out: Path) -> Path:
    """Write ``out/index.html``, ``summary.json`` and the figures; return the page."""
    vehicle = Vehicle(VehicleSpec.model_validate(campaign.vehicle)).with_model(
        campaign.config.model)
    mach = campaign.config.mach
    common = {"mach_min": mach.min, "mach_max": mach.max}
    s = {"inputs": inputs(campaign), "campaign": summary(campaign.path).as_dict()}
    nominal = vehicle_margins(vehicle, points=POINTS, **common)
    s["nominal"] = {"minimum": nominal["minimum"], "requirements": nominal["requirements"],
                    "closed_loop_onset": nominal["closed_loop_onset"]}
    control_plots.margins_plot(nominal, out / "margins.png", title="nominal vehicle")
    response = loop_response(vehicle)
    s["nichols_mach"] = response["mach"]
    control_plots.nichols_bode(response, out / "nichols.png", title="nominal vehicle")
    stations = np.linspace(0.0, vehicle.mesh.length, STATIONS)
    sweep = station_sweep(vehicle, "rate_gyro", stations, points=10, **common)
    control_plots.placement_plot(sweep, out / "placement.png", title="nominal vehicle")
    s["slope_sign_changes"] = sweep["slope_sign_changes"]
    return _finish(campaign, out, s, frequency_rule(vehicle, points=POINTS, **common),
                   nominal["requirements"], "control.html.j2")


def _finish(campaign, out: Path, s: dict, rule: dict, requirements: dict,
            template: str) -> Path:
    """What both pages end with: the frequency rule's verdicts, the margins'
    distributions over the runs, ``summary.json`` and the page rendered from it."""
    s["frequency_rule"] = {"meets": rule["meets"], "corners": rule["corners"],
                           "rule": rule["rule"]}
    results = campaign.results()
    ok = results[results["status"] == "ok"]
    control_plots.margin_distributions(ok, list(MARGIN_COLUMNS), requirements,
                               out / "margin-distributions.png")
    write_json(out / "summary.json", s)  # strict: it names a value with no JSON form
    s = plain(s)  # the page shows what summary.json holds: undefined numbers null
    html = render(s, template)
    with atomic_path(out / "index.html") as tmp:
        tmp.write_text(html)
    return out / "index.html"


def build_book(campaign, out: Path) -> Path:
    """The page of a campaign on a data-book vehicle: each event's probability, the
    worst margins' distributions, the nominal book's margins at its flight points, its
    Nichols chart at the first, and the frequency rule; ``out/index.html``,
    ``summary.json`` and the figures."""
    import torch

    from fem.flight.databook.plant import DataBook
    from fem.flight.databook.spec import databook_spec
    from fem.flight.databook.studies import book_frequency_rule, book_margins_dict
    from fem.flight.loop.residues import GRID, residues

    book = DataBook(databook_spec(campaign.vehicle))
    s = {"inputs": inputs(campaign), "campaign": summary(campaign.path).as_dict(),
         "axis": book.axis}
    nominal = book_margins_dict(book)
    s["nominal"] = {"minimum": nominal["minimum"], "requirements": nominal["requirements"],
                    "closed_loop_onset": nominal["closed_loop_onset"]}
    control_plots.margins_plot(nominal, out / "margins.png", title="nominal data book")
    m, parts = book.loop_parts(book.points[:1])
    w = torch.as_tensor(GRID)[None]
    L = residues(m, parts).on_axis(w).numpy()[0]
    s["nichols_at"] = float(book.points[0])
    control_plots.nichols_bode({"omega": GRID, "L": L, book.axis: float(book.points[0])},
                       out / "nichols.png", title="nominal data book")
    return _finish(campaign, out, s, book_frequency_rule(book), nominal["requirements"],
                   "databook.html.j2")
