"""The report of a design study (``lvstab design``, docs/design.md): ``DIR/report/
index.html`` with ``summary.json`` beside it, from the study's ``result.json``: the start
and the best with their fresh-sample intervals, which requirement fails how often for
each, the margins of both along the trajectory (the nominal vehicle), the optimiser's
history, a slice of the probability along each design variable around the best and,
with step requirements, the step responses of both."""

from pathlib import Path

import numpy as np

from lvstab.storage import atomic_path, write_json
from workflows.reports.control_plots import margins_plot
from workflows.reports.page import render
from workflows.reports.plots import PALETTE, plt, save_figure


def build_design(out: str | Path, result: dict, start_vehicle: dict) -> Path:
    """Write the report of the study in ``out`` (its ``result`` and the starting
    vehicle's spec dict); the page's path."""
    from fem.flight.definition.spec import VehicleSpec
    from fem.flight.definition.vehicle import Vehicle, load_vehicle
    from fem.flight.studies.margin_studies import vehicle_margins

    out = Path(out)
    page = out / "report"
    page.mkdir(parents=True, exist_ok=True)
    figures = []
    if start_vehicle.get("kind") != "databook":
        start = Vehicle(VehicleSpec.model_validate(start_vehicle))
        best = load_vehicle(result["design_file"])
        for name, vehicle in (("start", start), ("best", best)):
            margins_plot(vehicle_margins(vehicle, points=40), page / f"margins-{name}.png",
                         title=f"{name}: {vehicle.spec.name}")
            figures.append((f"margins-{name}.png", f"The {name} design's margins along the "
                            "trajectory (the nominal vehicle)."))
    history_plot(result["history"], page / "history.png")
    figures.append(("history.png", "The optimiser's history: each design's probability on "
                    "the scoring samples, and the best so far."))
    slices_plot(result["slices"], result["variables"], page / "slices.png")
    figures.append(("slices.png", "The probability along each design variable across its "
                    "bounds, the others at the best design."))
    events_plot(result, page / "events.png")
    figures.append(("events.png", "Each requirement's failure share on the fresh samples, "
                    "the start against the best."))
    if "steps" in result:
        steps_plot(result["steps"], page / "steps.png")
        figures.append(("steps.png", "The attitude command's unit step at each named flight "
                        f"state ({result['steps']['shown']}), the start against the best; "
                        "the requirement's rise and overshoot are each sample's."))
    summary = {**{k: v for k, v in result.items() if k != "history"}, "figures": figures}
    write_json(page / "summary.json", summary)
    with atomic_path(page / "index.html") as tmp:
        Path(tmp).write_text(render(summary, "design.html.j2"))
    return page / "index.html"


def history_plot(history: list[dict], path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(7, 3.5))
    p = np.array([np.nan if h["p_pass"] is None else h["p_pass"] for h in history])
    ax.plot(np.arange(p.size), p, "o", ms=3, color=PALETTE[0], label="design")
    ax.plot(np.arange(p.size), np.fmax.accumulate(np.nan_to_num(p, nan=0.0)), "-",
            color=PALETTE[1], label="best so far")
    ax.set_xlabel("trial")
    ax.set_ylabel("P(every requirement met)")
    ax.legend(loc="lower right")
    return save_figure(fig, path)


def slices_plot(slices: dict, variables: dict, path: Path) -> Path:
    n = max(1, len(slices))
    fig, axes = plt.subplots(1, n, figsize=(3.2 * n, 3), squeeze=False)
    for ax, (name, s) in zip(axes[0], slices.items(), strict=False):
        ax.plot(s["values"], s["p_pass"], "o-", color=PALETTE[0])
        ax.axvline(variables[name]["best"], color=PALETTE[1], ls="--", lw=1)
        if variables[name]["start"] is not None:
            ax.axvline(variables[name]["start"], color="grey", ls=":", lw=1)
        ax.set_xlabel(name.removeprefix("control/"), fontsize=8)
        ax.set_ylim(-0.02, 1.02)
    axes[0][0].set_ylabel("P(every requirement met)")
    return save_figure(fig, path)


def events_plot(result: dict, path: Path) -> Path:
    names = sorted(set(result["start"]["fresh"]["events"]) | set(result["best"]["fresh"]
                                                                    ["events"]))
    x = np.arange(len(names))
    fig, ax = plt.subplots(figsize=(max(5, 0.8 * len(names)), 3.5))
    for k, (which, color) in enumerate((("start", "grey"), ("best", PALETTE[0]))):
        shares = [result[which]["fresh"]["events"].get(n, 0.0) for n in names]
        ax.bar(x + (k - 0.5) * 0.4, shares, 0.4, color=color, label=which)
    ax.set_xticks(x, names, rotation=30, ha="right", fontsize=8)
    ax.set_ylabel("failure share (fresh samples)")
    ax.legend()
    return save_figure(fig, path)


def steps_plot(steps: dict, path: Path) -> Path:
    """The command's step response at each named state: start (grey) and best."""
    n = len(steps["at"])
    fig, axes = plt.subplots(1, n, figsize=(3.6 * n, 3), squeeze=False)
    t = np.asarray(steps["t"])
    for i, ax in enumerate(axes[0]):
        for which, color in (("start", "grey"), ("best", PALETTE[0])):
            r = steps[which]
            ax.plot(t, r["y"][i], color=color,
                    label=f"{which}: rise {r['rise_time'][i]:.2f} s, "
                          f"overshoot {100 * r['overshoot'][i]:.0f} %")
        ax.axhline(1.0, color="k", lw=0.5, ls=":")
        axis = "Mach" if steps.get("axis", "mach") == "mach" else steps["axis"]
        ax.set_title(f"{axis} {steps['at'][i]:g}", fontsize=9)
        ax.set_xlabel("t (s)")
        ax.legend(fontsize=7, loc="lower right")
    axes[0][0].set_ylabel("attitude / command")
    return save_figure(fig, path)
