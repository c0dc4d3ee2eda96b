"""The loop's margins along trajectories: many samples at many flight states
(:func:`trajectory_margins`, :func:`margins_at` for any plant), each sample's worst
margin and where it lies, and the closed loop's rigid pitch pair (:class:`TrajectoryMargins`).
"""

import warnings
from dataclasses import dataclass

import numpy as np
import torch

from fem.flight.loop.margins import StateMargins, bending_ratio, state_margins
from fem.flight.loop.parts import LoopParts
from fem.matrices import Matrices
from lvstab.jsonout import plain

# -- along the trajectory ------------------------------------------------------------------
MARGINS = ("rigid_gain_margin_low_db", "rigid_gain_margin_high_db", "rigid_phase_margin_deg",
           "disk_gain_margin_db")


# the margins' worst direction: the lower gain margin is negative, worst nearest zero
WORST = {"rigid_gain_margin_low_db": "max", "rigid_gain_margin_high_db": "min",
         "rigid_phase_margin_deg": "min", "disk_gain_margin_db": "min"}


@dataclass(frozen=True)
class TrajectoryMargins:
    """Margins of `n_samples` vehicles at `n_mach` flight states each (arrays
    `n_samples x n_mach`, bending ones `n_samples x n_mach x N_BENDING`), the closed
    loop's rigid pitch pair (`n_samples x n_mach` complex, ``Im >= 0``), whether the
    closed loop is stable there, and the requirements (dB, degrees)."""

    mach: np.ndarray
    margins: StateMargins
    rigid_poles: np.ndarray
    closed_loop_stable: np.ndarray
    requirements: dict
    axis: str = "mach"  # what ``mach`` holds: Mach numbers, or a data book's time (s)

    def shaped(self, name: str) -> np.ndarray:
        value = getattr(self.margins, name)
        return value.reshape(*self.mach.shape, *value.shape[1:])

    def minimum(self, i: int = 0) -> dict:
        """Sample ``i``'s worst value of each margin along the trajectory and its Mach
        (``None`` where no state has that crossover), the bending modes the vehicle has
        (a mode no state has is left out), each with its verdict (:func:`verdict`:
        ``requirement``, ``met``, ``short_by``)."""
        out = self._minimum(i)
        for name, entry in out.items():
            entry.update(verdict(name, entry, self.requirements))
        return out

    def _minimum(self, i: int) -> dict:
        out = {}
        for name in MARGINS:
            v = self.shaped(name)[i]
            if not np.isfinite(v).any():
                out[name] = {"value": None, self.axis: None}
                continue
            j = int(np.nanargmax(v) if WORST[name] == "max" else
                    np.nanargmin(np.where(np.isfinite(v), v, np.inf)))
            out[name] = {"value": float(v[j]), self.axis: float(self.mach[i, j])}
        delay = self.shaped("delay_margin")[i]  # inf: no gain crossover at that state
        j = int(np.argmin(delay))
        out["delay_margin_s"] = ({"value": float(delay[j]), self.axis: float(self.mach[i, j])}
                                 if np.isfinite(delay[j]) else {"value": None, self.axis: None})
        margin = self.shaped("bending_margin")[i]
        kind = self.shaped("bending_kind")[i]
        r = self.requirements
        ratio = bending_ratio(kind, margin, r)
        ratio = np.where(np.isfinite(ratio), ratio, np.inf)  # no crossover: never the worst
        has = ~np.isnan(self.shaped("bending_frequency")[i]).all(axis=0)  # modes it has
        for k in np.flatnonzero(has):
            j = int(np.argmin(ratio[:, k]))
            out[f"bending_{k + 1}"] = {"value": plain(margin[j, k]), "kind": kind[j, k],
                                       self.axis: float(self.mach[i, j])}
        if self.n_slosh:
            margin, kind = self.shaped("slosh_margin")[i], self.shaped("slosh_kind")[i]
            need = {"bending_gain_db": r.get("slosh_gain_db", 6.0),
                    "bending_phase_deg": r.get("slosh_phase_deg", 30.0)}
            ratio = bending_ratio(kind, margin, need)
            ratio = np.where(np.isfinite(ratio), ratio, np.inf)
            for k in range(margin.shape[1]):
                j = int(np.argmin(ratio[:, k]))
                out[f"slosh_{k + 1}"] = {"value": plain(margin[j, k]), "kind": kind[j, k],
                                         self.axis: float(self.mach[i, j])}
        return out

    def worst(self) -> dict[str, np.ndarray]:
        """Each sample's worst value of every margin over its states (`n_samples` each:
        NaN where it has no crossover anywhere), the bending modes' and the slosh modes'
        as the ratio to their requirement (``bending_k_margin_ratio``,
        ``slosh_k_margin_ratio``; a mode with no crossover at a state counts 0 there)."""
        out = {}
        with np.errstate(invalid="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN: no crossover anywhere
            for name in MARGINS:
                pick = np.nanmax if WORST[name] == "max" else np.nanmin
                out[name] = pick(self.shaped(name), axis=1)
        r = self.requirements
        groups = [("bending", r)]
        if self.n_slosh:
            groups.append(("slosh", {"bending_gain_db": r["slosh_gain_db"],
                                     "bending_phase_deg": r["slosh_phase_deg"]}))
        for group, need in groups:
            ratio = bending_ratio(self.shaped(f"{group}_kind"), self.shaped(f"{group}_margin"),
                                  need)
            ratio = np.where(np.isfinite(ratio), ratio, 0.0)  # no crossover: fails
            for k in range(ratio.shape[2]):
                out[f"{group}_{k + 1}_margin_ratio"] = ratio[:, :, k].min(axis=1)
        return out

    @property
    def n_slosh(self) -> int:
        """The slosh modes reported (0 unless the plant names them)."""
        m = self.margins.slosh_margin
        return 0 if m is None else int(m.shape[1])

    def as_dict(self, i: int = 0) -> dict:
        """Sample ``i`` as the JSON of ``lvstab margins``."""
        m = self.margins
        at = lambda name: [plain(v) for v in self.shaped(name)[i]]  # noqa: E731
        bending = [{"mode": k + 1,
                    "frequency": [plain(v) for v in self.shaped("bending_frequency")[i][:, k]],
                    "peak_db": [plain(v) for v in self.shaped("bending_peak_db")[i][:, k]],
                    "kind": list(self.shaped("bending_kind")[i][:, k]),
                    "margin": [plain(v) for v in self.shaped("bending_margin")[i][:, k]]}
                   for k in range(m.bending_margin.shape[1])
                   if not np.isnan(self.shaped("bending_frequency")[i][:, k]).all()]
        slosh = {} if not self.n_slosh else {"slosh": [
            {"mode": k + 1,
             "frequency": [plain(v) for v in self.shaped("slosh_frequency")[i][:, k]],
             "peak_db": [plain(v) for v in self.shaped("slosh_peak_db")[i][:, k]],
             "kind": list(self.shaped("slosh_kind")[i][:, k]),
             "margin": [plain(v) for v in self.shaped("slosh_margin")[i][:, k]]}
            for k in range(self.n_slosh)]}
        return {self.axis: [float(x) for x in self.mach[i]],
                **{name: at(name) for name in MARGINS},
                "rigid_crossover": at("rigid_crossover"),
                "disk_phase_margin_deg": at("disk_phase_margin_deg"),
                "delay_margin_s": at("delay_margin"),
                "bending": bending, **slosh,
                "rigid_poles": [[float(p.real), float(p.imag)] for p in self.rigid_poles[i]],
                "closed_loop_stable": [bool(b) for b in self.closed_loop_stable[i]],
                "requirements": self.requirements,
                "minimum": self.minimum(i)}


def verdict(name: str, entry: dict, requirements: dict) -> dict:
    """Whether a worst margin (``entry`` of :meth:`TrajectoryMargins.minimum`) meets its
    requirement: ``requirement`` (dB or degrees, the lower gain margin's negative; None
    for the disk and delay margins, which have none), ``met`` (None without a
    requirement or, for the rigid phase margin, without a crossover) and ``short_by``
    (how far the margin falls short, positive; None where it is met). No crossover:
    the rigid gain margins have no limit there (met); a bending or slosh mode counts as
    failing, as the campaigns' ratio does."""
    r, value = requirements, entry["value"]
    group = name.partition("_")[0]
    if name == "rigid_gain_margin_low_db":
        need, sense, missing = -r["rigid_gain_db"], -1, True
    elif name == "rigid_gain_margin_high_db":
        need, sense, missing = r["rigid_gain_db"], 1, True
    elif name == "rigid_phase_margin_deg":
        need, sense, missing = r["rigid_phase_deg"], 1, None
    elif group in ("bending", "slosh") and entry.get("kind") in ("gain", "phase"):
        key = f"{group}_{'gain_db' if entry['kind'] == 'gain' else 'phase_deg'}"
        need, sense, missing = r.get(key, r[f"bending_{key.partition('_')[2]}"]), 1, False
    else:
        return {"requirement": None, "met": None, "short_by": None}
    if value is None:
        return {"requirement": float(need), "met": missing, "short_by": None}
    short = sense * (need - value)  # > 0: short of it
    return {"requirement": float(need), "met": bool(short <= 0),
            "short_by": float(short) if short > 0 else None}


def rigid_pair(values: np.ndarray, parts: LoopParts) -> np.ndarray:
    """Each state's closed-loop rigid pitch pair (``Im >= 0``): of the closed-loop poles
    below the bending modes, the one nearest the designed ``s_c`` (scheduled gains) or
    the complex one of smallest modulus (given gains)."""
    omega_c, zeta_c = parts.rigid["omega_c"].numpy(), parts.rigid["zeta_c"].numpy()
    out = np.empty(values.shape[0], dtype=complex)
    for i, row in enumerate(values):
        upper = row[(row.imag >= 0) & (np.abs(row) > 1e-9)]
        if np.isfinite(omega_c[i]):
            target = omega_c[i] * (-zeta_c[i] + 1j * np.sqrt(max(1 - zeta_c[i] ** 2, 0.0)))
            out[i] = upper[np.argmin(np.abs(upper - target))]
        else:
            complex_ = upper[upper.imag > 0]
            out[i] = complex_[np.argmin(np.abs(complex_))] if complex_.size else np.nan
    return out


def trajectory_margins(solver, params, mach: np.ndarray, *,
                       frequency_factors: np.ndarray | None = None,
                       trajectory=None) -> TrajectoryMargins:
    """The margins of every sample of ``params`` (resolved; a
    :class:`fem.flight.search.solver.Solver` with the loop) at the Mach numbers ``mach``
    (`n_samples x n_mach`, each row within the sample's trajectory); ``trajectory``:
    the samples' own (:func:`fem.flight.ascent.states.trajectories`), if at hand."""
    from fem.flight.ascent.states import trajectories

    traj = trajectories(solver.vehicle, params) if trajectory is None else trajectory
    n, k = mach.shape
    rows = np.repeat(np.arange(n), k)
    m, parts, _ = solver.loop_parts(params, traj, rows, mach.reshape(-1))
    return margins_at(m, parts, mach, solver.loop.requirements, solver.vehicle.omega1,
                      frequency_factors=frequency_factors)


def margins_at(m: Matrices, parts: LoopParts, at: np.ndarray, requirements: dict,
               scale: float, *, frequency_factors: np.ndarray | None = None,
               axis: str = "mach", modal=None) -> TrajectoryMargins:
    """The margins of a plant's loop at states ``m``, ``parts`` (`n * k` of them, row
    major) laid out as ``at`` (`n x k`: Mach numbers, or a data book's ``axis``),
    whatever the plant; ``scale`` (rad/s) sets the closed loop's stability tolerance
    (``Re <= 1e-6 scale``); ``modal``: the plant's modal form there, if at hand
    (:func:`fem.flight.loop.margins.state_margins`)."""
    from fem.feedback import closed_loop

    n, k = at.shape
    sm = state_margins(m, parts, frequency_factors=frequency_factors, modal=modal)
    values = torch.linalg.eigvals(closed_loop(m, parts.feedback())).numpy()
    stable = (values.real <= 1e-6 * scale).all(axis=1)
    return TrajectoryMargins(at, sm, rigid_pair(values, parts).reshape(n, k),
                             stable.reshape(n, k), requirements, axis)
