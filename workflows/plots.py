"""matplotlib figures of the analyses (PNG, headless)."""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from workflows.storage import atomic_path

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
    for k, j in enumerate(sweep.branches(count)):
        label = "rigid body" if s.rigid[j] else f"bending mode {s.mode[j]}"
        colour = "0.45" if s.rigid[j] else PALETTE[(int(s.mode[j]) - 1) % len(PALETTE)]
        if s.rigid[j] or s.mode[j] <= 3:
            focus.append(s.values[:, j].real)
        for ax, part in ((ax_re, s.values[:, j].real), (ax_im, s.values[:, j].imag)):
            ax.plot(s.params, part, color=colour, lw=1.2,
                    label=label if ax is ax_re and (not s.rigid[j] or k == 0) else None)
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
