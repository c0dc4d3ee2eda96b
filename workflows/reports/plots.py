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

def save_figure(fig, path: str | Path) -> Path:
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
    return save_figure(fig, path)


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
    return save_figure(fig, path)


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
    return save_figure(fig, path)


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
    return save_figure(fig, path)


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
    return save_figure(fig, path)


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
    return save_figure(fig, path)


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
    return save_figure(fig, path)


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
    return save_figure(fig, path)


def importance_bars(importance: dict, path) -> Path:
    """FORM's importance factors ``alpha_i^2`` by parameter (they sum to one)."""
    names = sorted(importance, key=lambda n: -importance[n])
    fig, ax = plt.subplots(figsize=(7, 3.2))
    ax.bar(np.arange(len(names)), [importance[n] for n in names], 0.6, color=PALETTE[0])
    ax.set_xticks(np.arange(len(names)), names, rotation=20, ha="right", fontsize=8)
    ax.set_ylabel("importance factor alpha^2 (-)")
    ax.set_ylim(0, 1)
    ax.grid(alpha=0.3, axis="y")
    return save_figure(fig, path)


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
    return save_figure(fig, path)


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
    return save_figure(fig, path)


