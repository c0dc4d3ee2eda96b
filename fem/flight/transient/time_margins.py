"""Time-domain margins: the loop gain scaled, or a delay added, until the vehicle's
response in time diverges (the SLS practice of checking frequency-domain margins in
the time domain), beside the frozen-time minima along the same trajectory.

Every setting is one sample of a batch (the law's ``control/gain_scale`` times a
factor, or ``control/delay`` plus an added delay: a fleet of vehicles that differ in
that number), so a grid of settings is integrated at once from the same start (a
``1`` degree attitude error and a small first bending displacement at the window's
start); its first diverging setting (:mod:`fem.flight.transient.divergence`, on the
gimbal angle: the loop's own effort, where a rigid and a bending instability both
show) brackets the margin, and a second grid inside the bracket refines it:
``rounds`` grids of ``points`` settings give the margin to ``(range / points^rounds)``.

The gain margins are the factors (dB) above and below the law's gain at which the
response first diverges, the delay margin the added delay (s); each with the time and
Mach number where its divergence starts. A margin past its search range is reported
as at least that range's end.
"""

import numpy as np

from fem.flight.ascent.parameters import Parameters
from fem.flight.ascent.variants import Variants
from fem.flight.definition.vehicle import Vehicle
from fem.flight.transient.divergence import divergence
from fem.flight.transient.simulate import Inputs, simulate
from lvstab.errors import InputError

RANGES = {"gain_high": (1.0, 10.0), "gain_low": (1.0, 0.1), "delay": (0.0, 0.2)}


def _runs(vehicle: Vehicle, which: str, settings: np.ndarray, window: dict) -> dict:
    """Each setting's divergence (a batch of vehicles that differ in it)."""
    base = vehicle.spec.control.delay
    if which == "delay":
        variants = Variants(values={"control/delay": base + settings})
    else:
        variants = Variants(values={"control/gain_scale": settings},
                            scaled=frozenset({"control/gain_scale"}))
    r = simulate(vehicle, Parameters(variants=variants), inputs=window["inputs"],
                 start=window["start"], end=window["end"], k=window["k"],
                 node_step=window["node_step"], dt=window["dt"])
    period = 2 * np.pi / vehicle.omega1
    return divergence(r.t, r.outputs["gimbal"], period, mach=r.mach)


def _search(vehicle: Vehicle, which: str, window: dict, points: int, rounds: int) -> dict:
    """The setting nearest the law's own (``RANGES[which][0]``) at which the response
    first diverges, bracketed by ``rounds`` grids of ``points``."""
    near, far = RANGES[which]
    log = which != "delay"
    lo, hi = near, far
    found = None
    for round_ in range(rounds):
        grid = (np.geomspace(lo, hi, points) if log else np.linspace(lo, hi, points))
        d = _runs(vehicle, which, grid, window)
        if d["diverged"][0] and round_ == 0:
            raise InputError("control: the response already diverges with the law as it is "
                             "(no margin to scale); see lvstab margins")
        hit = np.flatnonzero(d["diverged"])
        if not hit.size:
            break
        j = int(hit[0])
        found = {"value": float(grid[j]), "start": float(d["start"][j]),
                 "mach": float(d["mach"][j])}
        lo, hi = grid[j - 1], grid[j]
    if found is None:
        return {"value": float(far), "at_least": True, "start": None, "mach": None}
    return {**found, "at_least": False, "bracket": [float(lo), float(hi)]}


def time_margins(vehicle: Vehicle, *, start: float = 0.0, end: float | None = None,
                 k: int = 6, points: int = 12, rounds: int = 2, node_step: float = 0.02,
                 dt: float | None = None, attitude: float = np.radians(1.0)) -> dict:
    """The time-domain gain margins (dB, above and below the law's gain) and delay
    margin (s) of ``vehicle`` over the window, each with where its divergence starts,
    and the frozen-time minima of the same model along the same trajectory
    (:func:`fem.flight.studies.margin_studies.vehicle_margins` is a room above: the
    caller adds them)."""
    if vehicle.spec.control is None:
        raise InputError("--vehicle: time-domain margins need a control block (docs/control.md)")
    window = {"start": start, "end": end, "k": k, "node_step": node_step, "dt": dt,
              "inputs": Inputs(attitude=attitude, mode_amplitude=1e-4)}
    out = {}
    for which in ("gain_high", "gain_low", "delay"):
        found = _search(vehicle, which, window, points, rounds)
        if which != "delay":
            found["db"] = float(20 * np.log10(found["value"]))
        out[which] = found
    return out
