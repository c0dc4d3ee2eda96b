"""``lvstab simulate`` as a library call (docs/simulate.md): the vehicle's response in
time with its peaks and its divergence verdict, optionally the time-domain margins
beside the frozen-time minima and the open loop's flutter in time, and the response
as a CSV table."""

from pathlib import Path

import numpy as np

from lvstab.storage import atomic_path

UNITS = {"attitude": "rad", "rate": "rad/s", "attitude_sensor": "rad", "rate_gyro": "rad/s",
         "gimbal": "rad", "lateral_velocity": "m/s", "wind": "m/s", "angle_of_attack": "rad"}


def run_simulation(vehicle, params, *, start: float = 0.0, end: float | None = None,
                   dt: float | None = None, node_step: float = 0.02, k: int = 6,
                   loop: bool | None = None, method: str = "reduced", inputs=None,
                   stations: tuple = (),
                   margins: bool = False, flutter: bool = False,
                   csv: str | Path | None = None) -> tuple[dict, object]:
    """The result (a JSON-able dict) and the :class:`Response` of sample 0 of
    ``params`` (the first; a batch's others are the campaigns')."""
    from fem.flight.transient.divergence import divergence
    from fem.flight.transient.simulate import Inputs, simulate

    inputs = Inputs() if inputs is None else inputs
    r = simulate(vehicle, params.take([0]) if params.size > 1 else params, start=start,
                 end=end, dt=dt, node_step=node_step, inputs=inputs, k=k, loop=loop,
                 stations=stations, method=method)
    out = {"vehicle": vehicle.spec.name, "closed": r.closed, "modes": k, "method": method,
           "window": [float(r.t[0]), float(r.t[-1])],
           "mach": [float(r.mach[0, 0]), float(r.mach[0, -1])],
           "steps": int(r.t.size - 1), "dt": float(r.t[1] - r.t[0]), "node_step": node_step,
           "peaks": _peaks(r)}
    unforced = not (inputs.command or inputs.gust is not None or inputs.wind is not None)
    if unforced and r.t[-1] - r.t[0] > 1.0:
        y, measure = ((r.outputs["gimbal"], "gimbal angle") if r.closed else
                      (np.abs(r.modes[:, :, 2:]).max(axis=2), "elastic coordinates"))
        d = divergence(r.t, y, 2 * np.pi / vehicle.omega1, mach=r.mach)
        diverged = bool(d["diverged"][0])
        out["divergence"] = {
            "diverged": diverged, "growth": float(d["growth"][0]), "measure": measure,
            "start": float(d["start"][0]) if diverged else None,
            "mach": float(d["mach"][0]) if diverged else None}
    if margins:
        from fem.flight.studies.time_domain import time_domain_check

        out["margins"] = time_domain_check(vehicle, k=k, node_step=node_step, dt=dt)
    if flutter:
        from fem.flight.transient.quasi_static import flutter_in_time

        out["flutter"] = flutter_in_time(vehicle, k=k, node_step=node_step, dt=dt)
    if csv is not None:
        write_csv(r, csv)
        out["csv"] = str(csv)
    return out, r


def _peaks(r) -> dict:
    """Each output's largest magnitude, when and at what Mach number (sample 0)."""
    out = {}
    series = {**r.outputs, **coordinates(r)}
    for name, y in series.items():
        j = int(np.argmax(np.abs(y[0])))
        out[name] = {"value": float(np.abs(y[0, j])), "time": float(r.t[j]),
                     "mach": float(r.mach[0, j]),
                     "unit": "N m" if name.startswith("moment@") else
                     "m" if name.startswith("slosh_") else UNITS.get(name, "")}
    return out


def coordinates(r) -> dict:
    """The elastic and slosh coordinates by name (`B x T` each): ``bending_k`` (the
    reduced route's k-th elastic stationary mode), ``slosh_k`` (the k-th slosh mass's
    lateral displacement, m), after the two rigid ones."""
    kinds = r.kinds or ("rigid", "rigid") + ("bending",) * (r.modes.shape[2] - 2)
    out, count = {}, {}
    for i, kind in enumerate(kinds):
        if kind == "rigid":
            continue
        count[kind] = count.get(kind, 0) + 1
        out[f"{kind}_{count[kind]}"] = r.modes[:, :, i]
    return out


def write_csv(r, path: str | Path) -> Path:
    """Time, Mach, every output and every structural coordinate of sample 0, atomically."""
    import pandas as pd

    table = {"t": r.t, "mach": r.mach[0], **{k: v[0] for k, v in r.outputs.items()},
             **{k: v[0] for k, v in coordinates(r).items()}}
    for i in range(r.modes.shape[2]):
        table[f"q{i + 1}"] = r.modes[0, :, i]
    path = Path(path)
    with atomic_path(path) as tmp:
        pd.DataFrame(table).to_csv(tmp, index=False)
    return path
