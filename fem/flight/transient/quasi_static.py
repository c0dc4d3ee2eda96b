"""The frozen-time assumption measured on the open-loop vehicle's flutter.

The frozen-time search says where a bending branch crosses into the right half-plane
(the onset Mach). In flight the vehicle keeps accelerating: the mode's amplitude only
starts to grow there, and grows at the rate the frozen eigenvalue gives at each later
instant if the quasi-static assumption holds. :func:`flutter_in_time` flies the
open-loop vehicle from lift-off with the first bending mode slightly displaced and
reports, beside the frozen onset, the Mach number at which the mode's amplitude has
grown by a factor ``e`` after it (the time response), and the same Mach number as the
frozen-time rates predict it (``integral of Re lambda(t) dt = 1`` from the onset on):
where the two agree, the frozen states describe the vehicle in flight.
"""

import numpy as np
import torch
from scipy.integrate import cumulative_trapezoid

from fem.flight.ascent.parameters import Parameters
from fem.flight.ascent.states import trajectories
from fem.flight.definition.vehicle import Vehicle
from fem.flight.search.onset import onset_mach
from fem.flight.transient.divergence import grown_by
from fem.flight.transient.schedule import schedule
from fem.flight.transient.simulate import Inputs, fly


def flutter_in_time(vehicle: Vehicle, *, k: int = 6, node_step: float = 0.02,
                    dt: float | None = None, amplitude: float = 1e-4) -> dict:
    """The open loop's first bending mode in time against its frozen onset (module
    docstring): ``onset`` (Mach, the search's of the same ``k`` modes), ``onset_time``,
    ``e_fold_mach`` and ``e_fold_time`` (the time response), ``predicted_mach`` and
    ``predicted_time`` (the frozen rates' integral), and the rate at the e-fold."""
    p = Parameters()
    onset = onset_mach(vehicle, p, k=k, loop=False)
    mach = float(onset.mach[0])
    if bool(onset.censored[0]) or not np.isfinite(mach):
        return {"onset": None, "modes": k}
    traj = trajectories(vehicle, p.resolved(vehicle.chamber_pressure))
    t_on = float(traj.at_mach(np.array([mach])).time[0, 0])
    s = schedule(vehicle, p, 0.0, float(np.min(traj.burnout_time)), node_step=node_step, k=k,
                 loop=False)
    r = fly(s, Inputs(mode_amplitude=amplitude), dt)
    period = 2 * np.pi / vehicle.omega1
    first = r.modes[:, :, 2]  # the first elastic stationary mode's coordinate
    t_e = float(grown_by(r.t, first, period, t_on)[0])
    rate = _bending_rate(s, vehicle.omega1)
    after = s.nodes >= t_on
    grown = cumulative_trapezoid(rate[after], s.nodes[after], initial=0)
    t_p = float(np.interp(1.0, grown, s.nodes[after])) if grown[-1] >= 1.0 else np.nan
    at = lambda time: float(np.interp(time, s.nodes, s.mach[0]))  # noqa: E731
    return {"onset": mach, "onset_time": t_on,
            "e_fold_time": t_e, "e_fold_mach": at(t_e) if np.isfinite(t_e) else None,
            "predicted_time": t_p, "predicted_mach": at(t_p) if np.isfinite(t_p) else None,
            "modes": k, "amplitude": amplitude}


def _bending_rate(s, omega1: float) -> np.ndarray:
    """The frozen real part of the first bending branch at each node (`J`): the
    eigenvalue nearest ``i omega1`` in frequency among the oscillatory ones (the rigid
    pitch's divergence is real, the higher modes faster)."""
    values = torch.linalg.eigvals(s.A[:, 0]).numpy()  # J x N
    pick = np.where(values.imag > 0.3 * omega1, np.abs(values.imag - omega1), np.inf)
    return values.real[np.arange(values.shape[0]), np.argmin(pick, axis=1)]
