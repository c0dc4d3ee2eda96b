"""matplotlib figures of the attitude loop (PNG, headless): the margins along the
trajectory, the Nichols and Bode plots, the sensor placement sweep, a campaign's margin
distributions and the root locus."""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from workflows.reports.plots import PALETTE, save_figure


# -- flight control ------------------------------------------------------------------------
def margins_plot(margins: dict, path: str | Path, *, title: str = "") -> Path:
    """The margins against Mach with their requirement lines: rigid-body gain margins
    (lower and upper), phase margin, the bending modes' margins by kind."""
    r = margins["requirements"]
    axis = margins.get("axis", "mach")
    mach = np.asarray(margins[axis])
    value = lambda key: np.array([np.nan if v is None else v for v in margins[key]])  # noqa: E731
    fig, (ax_g, ax_p) = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    ax_g.plot(mach, -value("rigid_gain_margin_low_db"), color="0.3", label="rigid, lower (|GM|)")
    ax_g.plot(mach, value("rigid_gain_margin_high_db"), color="0.3", ls="--", label="rigid, upper")
    ax_g.plot(mach, value("disk_gain_margin_db"), color="tab:purple", ls=":", label="disk margin")
    ax_p.plot(mach, value("rigid_phase_margin_deg"), color="0.3", label="rigid body")
    for b in margins["bending"]:
        colour = PALETTE[(b["mode"] - 1) % len(PALETTE)]
        m = np.array([np.nan if v is None else v for v in b["margin"]])
        gain = np.array([k == "gain" for k in b["kind"]])
        ax_g.plot(mach, np.where(gain, m, np.nan), color=colour, label=f"bending {b['mode']}")
        ax_p.plot(mach, np.where(~gain, m, np.nan), color=colour, label=f"bending {b['mode']}")
    ax_g.axhline(r["rigid_gain_db"], color="crimson", lw=1, label="requirement")
    ax_p.axhline(r["rigid_phase_deg"], color="crimson", lw=1, label="requirement")
    ax_g.set_ylabel("gain margin (dB)")
    ax_p.set_ylabel("phase margin (deg)")
    ax_p.set_xlabel("Mach number" if axis == "mach" else "flight time (s)")
    for ax in (ax_g, ax_p):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=3)
    ax_g.set_title((title + "\n" if title else "") + "margins along the trajectory "
                   "(bending: gain stabilised above, phase stabilised below)")
    return save_figure(fig, path)


def nichols_bode(response: dict, path: str | Path, *, title: str = "") -> Path:
    """Nichols chart and Bode plot of the loop at one flight state (``response``:
    ``omega``, ``L`` complex, ``mach``), the critical point marked."""
    w, L = np.asarray(response["omega"]), np.asarray(response["L"])
    phase = np.degrees(np.unwrap(np.angle(L)))
    db = 20 * np.log10(np.abs(L))
    fig, (ax_n, ax_m, ax_p) = plt.subplots(3, 1, figsize=(8, 10))
    ax_n.plot(phase, db, color="tab:blue")
    for k in range(int(np.floor(phase.min() / 360)) - 1, int(np.ceil(phase.max() / 360)) + 1):
        ax_n.plot(-180 + 360 * k, 0, "x", color="crimson", ms=9)
    ax_n.set_xlabel("phase (deg)")
    ax_n.set_ylabel("|L| (dB)")
    where = (f"Mach {response['mach']:.3f}" if "mach" in response
             else f"t = {response['time']:g} s")
    ax_n.set_title((title + "\n" if title else "") + f"Nichols chart at {where}; x: the "
                   "critical point")
    ax_m.semilogx(w, db, color="tab:blue")
    ax_m.axhline(0, color="k", lw=0.8)
    ax_m.set_ylabel("|L| (dB)")
    ax_p.semilogx(w, phase, color="tab:blue")
    ax_p.set_ylabel("phase (deg)")
    ax_p.set_xlabel("frequency (rad/s)")
    for ax in (ax_n, ax_m, ax_p):
        ax.grid(alpha=0.3)
    return save_figure(fig, path)


def placement_plot(sweep: dict, path: str | Path, *, title: str = "") -> Path:
    """Each bending mode's worst margin along the trajectory against the sensor's
    station, the requirement met or not, and the stations where each mode's slope
    changes sign (vertical lines in the mode's colour)."""
    from fem.flight.loop.margins import bending_ratio

    x = np.asarray(sweep["stations"])
    fig, ax = plt.subplots(figsize=(8, 5))
    r = sweep["requirements"]
    for b in sweep["bending"]:
        colour = PALETTE[(b["mode"] - 1) % len(PALETTE)]
        m = np.array([np.nan if v is None else v for v in b["margin"]])
        ratio = bending_ratio(np.array(b["kind"], dtype=object), m, r)
        ax.plot(x, ratio, color=colour, marker=".", label=f"bending {b['mode']}")
    for node in sweep["slope_sign_changes"]:
        colour = PALETTE[(node["mode"] - 1) % len(PALETTE)]
        for s in node["stations"]:
            ax.axvline(s, color=colour, ls=":", lw=1)
    ax.axhline(1.0, color="crimson", lw=1, label="requirement")
    ax.set_yscale("log")
    ax.set_xlabel(f"{sweep['which'].replace('_', ' ')} station (m from the nose)")
    ax.set_ylabel("worst margin / requirement")
    ax.set_title((title + "\n" if title else "") + "sensor placement: dotted, where a "
                 "mode's slope changes sign")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return save_figure(fig, path)


def margin_distributions(results, columns: list[str], requirements: dict,
                         path: str | Path) -> Path:
    """Histograms of each margin's worst value over the campaign's runs, the
    requirement marked (the lower gain margin's as its negative; the bending modes'
    ratios at one)."""
    fig, axes = plt.subplots(2, 4, figsize=(12, 5.5))
    need = {"rigid_gain_margin_low_db": -requirements["rigid_gain_db"],
            "rigid_gain_margin_high_db": requirements["rigid_gain_db"],
            "rigid_phase_margin_deg": requirements["rigid_phase_deg"],
            "disk_gain_margin_db": None}
    for ax, name in zip(axes.ravel(), columns, strict=False):
        values = results[name].to_numpy(float)
        finite = values[np.isfinite(values)]
        if finite.size:
            ax.hist(finite, bins=30, color=PALETTE[0], alpha=0.8)
        line = need.get(name, 1.0)
        if line is not None:
            ax.axvline(line, color="crimson", lw=1.2)
        ax.set_title(name.replace("_", " "), fontsize=8)
        ax.text(0.02, 0.95, f"{finite.size} of {values.size} with a value",
                transform=ax.transAxes, fontsize=7, va="top")
        ax.grid(alpha=0.3)
    fig.suptitle("worst margin along the trajectory, per run; red: the requirement")
    return save_figure(fig, path)


def locus_plot(locus, path: str | Path, *, marks=None, title: str = "") -> Path:
    """The root locus (:class:`fem.flight.loop.locus.Locus`): each branch against the gain
    (colour by what it leaves), the open-loop poles (x) and the structure's zeros'
    neighbourhood as the branches end, the marked gains' poles (dots, labelled) and the
    axis crossings (diamonds, labelled with their gain)."""
    fig, ax = plt.subplots(figsize=(7, 8))
    colours = {"rigid": "0.25", "block": "tab:green"}
    shown = set()
    for j, label in enumerate(locus.labels):
        v = locus.poles[:, j]
        if (v.imag < -1e-9).all():
            continue
        colour = colours.get(label, PALETTE[(int(label.split()[-1]) - 1) % len(PALETTE)]
                             if label.startswith("bending") else "0.5")
        ax.plot(v.real, v.imag, color=colour, lw=1.2,
                label=None if label in shown else label)
        shown.add(label)
    structure, block = locus.open_loop
    for poles in (structure, block):
        poles = poles[poles.imag >= -1e-9]
        ax.plot(poles.real, poles.imag, "x", color="k", ms=8)
    for g in [] if marks is None else marks:
        v = locus.at(g)
        v = v[v.imag > 1e-9]
        ax.plot(v.real, v.imag, "o", color="k", ms=3)
        for z in v:
            ax.annotate(f"{g:g}", (z.real, z.imag), textcoords="offset points", xytext=(4, 3),
                        fontsize=7)
    for c in locus.crossings:
        if c["direction"] == "unstable_at_start":
            continue
        ax.plot(0, c["frequency"], "D", color="crimson", ms=5)
        ax.annotate(f"{c['gain']:.3g}", (0, c["frequency"]), textcoords="offset points",
                    xytext=(6, -10), fontsize=7, color="crimson")
    ax.axvline(0, color="k", lw=0.8)
    ax.axhline(0, color="k", lw=0.8)
    ax.set_xlabel("Re (1/s)")
    ax.set_ylabel("Im (rad/s)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title((title + "\n" if title else "") + "root locus against gain_scale; "
                 "x open loop, dots marked gains, diamonds axis crossings")
    return save_figure(fig, path)
