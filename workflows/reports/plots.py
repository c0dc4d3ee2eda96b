"""matplotlib figures of the analyses (PNG, headless)."""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from lvstab.storage import atomic_path

# tab10 without its grey, which marks the rigid-body branches
PALETTE = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2",
           "#17becf", "#bcbd22"]

def _save(fig, path: str | Path) -> Path:
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=130, bbox_inches="tight", format="png")
    plt.close(fig)
    return path


def root_locus(sweep, path: str | Path, *, title: str = "", count: int = 6) -> Path:
    """Real and imaginary parts against Mach (the paper's Figures 8-9): one colour per
    branch, unstable stretches drawn bold, the elastic onset marked."""
    s = sweep.sweep
    fig, (ax_re, ax_im) = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    focus = []  # the real parts that matter: rigid body and the first three modes
    labels = getattr(sweep, "labels", None)  # the closed loop's branch names
    for k, j in enumerate(sweep.branches(count)):
        if labels is not None:
            name = labels[j]
            rigid = not name.startswith("bending")
            number = int(name.split()[1]) if not rigid else 0
            label = {"rigid": "rigid body", "actuator": "actuator"}.get(name, name)
            colour = ("0.45" if name == "rigid" else "tab:brown" if rigid
                      else PALETTE[(number - 1) % len(PALETTE)])
        else:
            rigid, number = bool(s.rigid[j]), int(s.mode[j])
            label = "rigid body" if rigid else f"bending mode {number}"
            colour = "0.45" if rigid else PALETTE[(number - 1) % len(PALETTE)]
        if rigid or number <= 3:
            focus.append(s.values[:, j].real)
        for ax, part in ((ax_re, s.values[:, j].real), (ax_im, s.values[:, j].imag)):
            ax.plot(s.params, part, color=colour, lw=1.2,
                    label=label if ax is ax_re and (not rigid or k == 0 or labels) else None)
            unstable = np.where(s.values[:, j].real > s.sigma_tol, part, np.nan)
            ax.plot(s.params, unstable, color=colour, lw=3.5, alpha=0.8)
    onset = sweep.onset.as_dict()
    for ax in (ax_re, ax_im):
        if not onset["censored"]:
            ax.axvline(onset["mach"], color="crimson", ls="--", lw=1)
        ax.grid(alpha=0.3)
    ax_re.axhline(0, color="k", lw=0.8)
    low, high = np.min(focus), np.max(focus)
    pad = 0.1 * (high - low + 1e-9)
    ax_re.set_ylim(low - pad, high + pad)
    ax_re.set_ylabel("real part σ (1/s)")
    ax_im.set_ylabel("imaginary part ω (rad/s)")
    ax_im.set_xlabel("Mach number")
    text = ("no elastic onset in range" if onset["censored"] else
            f"elastic onset Mach {onset['mach']:.3f} ({onset['type']}, mode {onset['branch']})")
    ax_re.set_title((title + "\n" if title else "") + text + "; bold: unstable; "
                    "higher modes off scale")
    ax_re.legend(fontsize=8, ncol=2)
    return _save(fig, path)


def thrust_locus(sweeps, path: str | Path, *, speed: float, count: int = 4) -> Path:
    """Non-dimensional eigenvalues against ``Q/pi^2`` with and without the velocity
    terms (the paper's Figures 6-7)."""
    fig, (ax_re, ax_im) = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    for ts, style in zip(sweeps, ("-", ":"), strict=False):
        s = ts.sweep
        tag = "with" if ts.velocity_terms else "without"
        start = s.values[0]
        cols = [j for j in np.flatnonzero(~s.rigid) if start[j].imag >= 0 and s.mode[j] <= count]
        for j in sorted(cols, key=lambda j: s.mode[j]):
            colour = PALETTE[(int(s.mode[j]) - 1) % len(PALETTE)]
            ax_re.plot(s.params, s.values[:, j].real, style, color=colour,
                       label=f"mode {s.mode[j]}, {tag} velocity terms")
            ax_im.plot(s.params, s.values[:, j].imag, style, color=colour)
    ax_re.axhline(0, color="k", lw=0.8)
    ax_re.set_ylabel("real part of λ* (-)")
    ax_im.set_ylabel("imaginary part of λ* (-)")
    ax_im.set_xlabel("non-dimensional thrust Q/π²")
    ax_re.set_title(f"eigenvalues against thrust at c = {speed:g} m/s")
    ax_re.legend(fontsize=7, ncol=2)
    for ax in (ax_re, ax_im):
        ax.grid(alpha=0.3)
    return _save(fig, path)


def onset_distribution(onset: np.ndarray, m_req: float, path) -> Path:
    """Histogram and empirical CDF of the onset Mach with a 95 % DKW band."""
    fig, (ax_h, ax_c) = plt.subplots(1, 2, figsize=(10, 4))
    ax_h.hist(onset, bins=min(40, max(10, onset.size // 15)), color=PALETTE[0], alpha=0.8)
    for ax in (ax_h, ax_c):
        ax.axvline(m_req, color="crimson", ls="--", lw=1.2, label=f"M_req = {m_req:g}")
        ax.set_xlabel("elastic onset Mach number")
        ax.grid(alpha=0.3)
    ax_h.set_ylabel("runs")
    ax_h.legend(fontsize=8)
    x = np.sort(onset)
    f = np.arange(1, x.size + 1) / x.size
    eps = np.sqrt(np.log(2 / 0.05) / (2 * x.size))  # Dvoretzky-Kiefer-Wolfowitz, 95 %
    ax_c.step(x, f, where="post", color=PALETTE[0], label="empirical CDF")
    ax_c.fill_between(x, np.clip(f - eps, 0, 1), np.clip(f + eps, 0, 1), step="post",
                      color=PALETTE[0], alpha=0.2, label="95 % band (DKW)")
    ax_c.set_ylabel("P(onset <= M)")
    ax_c.legend(fontsize=8)
    return _save(fig, path)


def prior_posterior_onsets(onsets: dict[str, np.ndarray], m_req: float, path) -> Path:
    """The onset Mach's empirical CDF under each labelled sample set (prior, posterior),
    side by side with their histograms; censored runs (``inf``) count in the CDF's
    denominator and leave it below one."""
    fig, (ax_h, ax_c) = plt.subplots(1, 2, figsize=(10, 4))
    for i, (label, onset) in enumerate(onsets.items()):
        onset = np.asarray(onset, dtype=float)
        seen = onset[np.isfinite(onset)]
        colour = PALETTE[i % len(PALETTE)]
        ax_h.hist(seen, bins=min(40, max(8, seen.size // 15)), color=colour, alpha=0.5,
                  density=True, label=f"{label} ({onset.size} runs)")
        x = np.sort(seen)
        ax_c.step(x, np.arange(1, x.size + 1) / onset.size, where="post", color=colour,
                  label=label)
    for ax in (ax_h, ax_c):
        ax.axvline(m_req, color="black", ls="--", lw=1.0, label=f"M_req = {m_req:g}")
        ax.set_xlabel("elastic onset Mach number")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    ax_h.set_ylabel("density")
    ax_c.set_ylabel("P(onset <= M)")
    return _save(fig, path)


def convergence_plot(rows: list[dict], path) -> Path:
    fig, ax = plt.subplots(figsize=(6, 4))
    n = np.array([r["n"] for r in rows])
    p = np.array([r["p_failure"] for r in rows])
    low = np.array([r["p_failure_ci"][0] for r in rows])
    high = np.array([r["p_failure_ci"][1] for r in rows])
    ax.fill_between(n, low, high, color=PALETTE[0], alpha=0.2, label="95 % Clopper-Pearson")
    ax.plot(n, p, "o-", color=PALETTE[0], label="estimate")
    ax.set_xscale("log", base=2)
    ax.set_xlabel("samples N")
    ax.set_ylabel("P(onset < M_req)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def onset_against_parameters(frame, names: list[str], m_req: float, path) -> Path:
    """Onset against each of ``names``, five panels a row."""
    cols = min(5, len(names))
    rows = -(-len(names) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 3.2 * rows), sharey=True,
                             squeeze=False)
    units = {"chamber_pressure": "chamber pressure (MPa)"}
    for ax, name in zip(axes.flat, names, strict=False):  # the grid may have spare panels
        x = frame[name].to_numpy() / (1e6 if name == "chamber_pressure" else 1.0)
        ax.scatter(x, frame["onset_mach"], s=6, alpha=0.6, color=PALETTE[0])
        ax.axhline(m_req, color="crimson", ls="--", lw=1)
        ax.set_xlabel(units.get(name, f"{name} (-)"), fontsize=8)
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(names):]:
        ax.set_visible(False)
    for row in axes:
        row[0].set_ylabel("elastic onset Mach number")
    return _save(fig, path)


def stiffness_field(x: np.ndarray, factors: np.ndarray, log_std: np.ndarray, path) -> Path:
    """Realisations ``EI(x) / EI_file(x)`` (`n x n_points`) and the lognormal field's
    pointwise 95 % band (``log_std``: the truncated expansion's pointwise standard
    deviation of ``log EI``)."""
    fig, ax = plt.subplots(figsize=(7, 3.2))
    band = 1.96 * log_std
    ax.fill_between(x, np.exp(-band), np.exp(band), color=PALETTE[0], alpha=0.15,
                    label="95 % band (truncated expansion)")
    for k, row in enumerate(factors):
        ax.step(x, row, where="mid", lw=1.2, color=PALETTE[k % len(PALETTE)],
                label="campaign samples" if k == 0 else None)
    ax.axhline(1.0, color="k", lw=0.6)
    ax.set_xlabel("distance from the nose x (m)")
    ax.set_ylabel("EI(x) / EI of the vehicle file")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return _save(fig, path)


def sobol_bars(indices: dict, path) -> Path:
    names = list(indices)
    fig, ax = plt.subplots(figsize=(max(7.0, 0.45 * len(names)), 3.5))
    pos = np.arange(len(names))
    for k, (key, label) in enumerate((("S1", "first order"), ("ST", "total order"))):
        ax.bar(pos + (k - 0.5) * 0.38, [indices[n][key] for n in names], 0.38,
               yerr=[indices[n][key + "_conf"] for n in names], capsize=3, label=label,
               color=PALETTE[k])
    ax.set_xticks(pos, names, rotation=20, ha="right", fontsize=8)
    ax.set_ylabel("Sobol index of the onset Mach (-)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, axis="y")
    return _save(fig, path)


def importance_bars(importance: dict, path) -> Path:
    """FORM's importance factors ``alpha_i^2`` by parameter (they sum to one)."""
    names = sorted(importance, key=lambda n: -importance[n])
    fig, ax = plt.subplots(figsize=(7, 3.2))
    ax.bar(np.arange(len(names)), [importance[n] for n in names], 0.6, color=PALETTE[0])
    ax.set_xticks(np.arange(len(names)), names, rotation=20, ha="right", fontsize=8)
    ax.set_ylabel("importance factor alpha^2 (-)")
    ax.set_ylim(0, 1)
    ax.grid(alpha=0.3, axis="y")
    return _save(fig, path)


def parity(fe: np.ndarray, mean: np.ndarray, std: np.ndarray, path) -> Path:
    fig, ax = plt.subplots(figsize=(4.5, 4.5))
    ax.errorbar(fe, mean, yerr=1.96 * std, fmt="o", ms=3, alpha=0.7, color=PALETTE[0],
                ecolor="0.6", label="test runs, 95 % interval")
    lo, hi = float(min(fe.min(), mean.min())), float(max(fe.max(), mean.max()))
    ax.plot([lo, hi], [lo, hi], "k-", lw=0.8)
    ax.set_xlabel("onset Mach, finite element model")
    ax.set_ylabel("onset Mach, surrogate")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def mode_shape_plot(x: np.ndarray, w: np.ndarray, title: str, path) -> Path:
    fig, ax = plt.subplots(figsize=(8, 3))
    ax.plot(x, w.real, color=PALETTE[0], label="real part")
    ax.plot(x, w.imag, color=PALETTE[1], ls="--", label="imaginary part")
    ax.plot(x, np.abs(w), color="0.5", lw=0.8, label="modulus")
    ax.axhline(0, color="k", lw=0.6)
    ax.set_xlabel("distance from the nose x (m)")
    ax.set_ylabel("transverse displacement w (normalised)")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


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
    return _save(fig, path)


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
    return _save(fig, path)


def placement_plot(sweep: dict, path: str | Path, *, title: str = "") -> Path:
    """Each bending mode's worst margin along the trajectory against the sensor's
    station, the requirement met or not, and the stations where each mode's slope
    changes sign (vertical lines in the mode's colour)."""
    from fem.flight.margins import bending_ratio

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
    return _save(fig, path)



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
    return _save(fig, path)


def locus_plot(locus, path: str | Path, *, marks=None, title: str = "") -> Path:
    """The root locus (:class:`fem.flight.locus.Locus`): each branch against the gain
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
    return _save(fig, path)
