"""The vehicle in time drawn (``lvstab simulate --plot``): each output against time,
Mach number on the top axis, sample 0 of a batch (the others faint)."""

from pathlib import Path

import numpy as np

from workflows.reports.plots import PALETTE, plt, save_figure

UNITS = {"attitude": ("attitude (deg)", np.degrees), "rate": ("rate (deg/s)", np.degrees),
         "attitude_sensor": ("attitude sensor (deg)", np.degrees),
         "rate_gyro": ("rate gyro (deg/s)", np.degrees),
         "gimbal": ("gimbal angle (deg)", np.degrees),
         "lateral_velocity": ("lateral velocity (m/s)", lambda v: v),
         "wind": ("wind (m/s)", lambda v: v),
         "angle_of_attack": ("angle of attack (deg)", np.degrees)}


def response_plot(t: np.ndarray, mach: np.ndarray, outputs: dict, path: str | Path,
                  title: str = "") -> Path:
    """One panel per output (`B x T` each; moments in kN m), stacked over time."""
    names = list(outputs)
    fig, axes = plt.subplots(len(names), 1, figsize=(8, 1.7 * len(names) + 0.8),
                             sharex=True, squeeze=False)
    for ax, name in zip(axes[:, 0], names, strict=True):
        label, f = UNITS.get(name, (f"{name.replace('moment@', 'moment at ')} m (kN m)"
                                    if name.startswith("moment@") else name,
                                    (lambda v: v / 1e3) if name.startswith("moment@")
                                    else (lambda v: v)))
        y = f(outputs[name])
        for b in range(1, y.shape[0]):
            ax.plot(t, y[b], color="grey", lw=0.4, alpha=0.4)
        ax.plot(t, y[0], color=PALETTE[0], lw=0.9)
        ax.set_ylabel(label, fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("time from lift-off (s)")
    top = axes[0, 0].secondary_xaxis(
        "top", functions=(lambda s: np.interp(s, t, mach[0]),
                          lambda m: np.interp(m, mach[0], t)))
    top.set_xlabel("Mach")
    if title:
        fig.suptitle(title, fontsize=10)
    return save_figure(fig, path)
