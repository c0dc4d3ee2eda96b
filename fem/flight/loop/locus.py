"""The root locus against the loop gain: the closed loop's poles as ``gain_scale``
runs over a range, at one flight state of any plant (a beam's or a data book's: the
same :class:`fem.flight.loop.parts.LoopParts`), the classical literature's plot.

The gains ``K_y = gain_scale [K_p, K_d]`` scale with ``gain_scale``, so the locus is the
closed loop of the state's parts with ``K_y`` rescaled (:func:`root_locus`): branches
followed by continuity (:func:`fem.tracking.track`, a step halved where a match is
ambiguous), each named by the open-loop pole it leaves (``rigid``, ``bending k``, or the
block's own: ``actuator``/``filter``), and every crossing of the imaginary axis bisected
on the gain (:func:`crossings`) to :data:`XTOL` relative, then a secant step to where
the real part is zero.
"""

from dataclasses import dataclass, replace

import numpy as np
import torch

from fem.eigen import sort_by_modulus, state_matrix
from fem.feedback import closed_loop
from fem.flight.loop.parts import LoopParts
from fem.matrices import Matrices
from fem.stability import SIGMA_TOL
from fem.tracking import match_batch, track

XTOL = 1e-7  # relative width of a crossing gain's bracket
N_RIGID = 4  # the rigid body's open-loop poles (two modes: drift and pitch)


@dataclass(frozen=True)
class Locus:
    """``gains``: `n_gains` ascending; ``poles``: `n_gains x n_poles` complex, column ``j``
    one branch; ``labels``: `n_poles` (what each branch leaves); ``open_loop``: the
    structure's poles and the block's (`n`, `n_z`); ``crossings``: ``[{"gain",
    "frequency", "branch", "direction"}]`` (``into_rhp``, ``into_lhp``, or
    ``unstable_at_start``)."""

    gains: np.ndarray
    poles: np.ndarray
    labels: list[str]
    open_loop: tuple[np.ndarray, np.ndarray]
    crossings: list[dict]
    tolerance: float

    def stable(self) -> np.ndarray:
        """Whether the closed loop is stable at each gain (`n_gains`)."""
        return (self.poles.real <= self.tolerance).all(axis=1)

    def at(self, gain: float) -> np.ndarray:
        """The poles at the tracked gain nearest ``gain`` (`n_poles`)."""
        return self.poles[int(np.argmin(np.abs(self.gains - gain)))]

    def as_dict(self, marks: np.ndarray | None = None) -> dict:
        def pairs(v):
            return [[float(z.real), float(z.imag)] for z in v]
        out = {"gains": [float(g) for g in self.gains],
               "branches": [{"label": lab, "poles": pairs(self.poles[:, j])}
                            for j, lab in enumerate(self.labels)],
               "open_loop": {"structure": pairs(self.open_loop[0]),
                             "block": pairs(self.open_loop[1])},
               "crossings": self.crossings,
               "stable_gains": self.stable_gains()}
        if marks is not None:
            out["marks"] = [{"gain": float(g), "poles": pairs(self.at(g)),
                             "stable": bool((self.at(g).real <= self.tolerance).all())}
                            for g in marks]
        return out


    def stable_gains(self) -> list[list[float]]:
        """The ranges of gains where the closed loop is stable, ``[low, high]``: each run
        of stable grid gains, its ends moved to the bisected crossings in the grid
        intervals beside it (the range's own ends where the run reaches them)."""
        g, ok = self.gains, self.stable()
        cross = np.array([c["gain"] for c in self.crossings
                          if c["direction"] != "unstable_at_start"])
        out, start = [], None
        for i, good in enumerate([*ok, False]):
            if good and start is None:
                start = i
            if not good and start is not None:
                lo, hi = float(g[start]), float(g[i - 1])
                if start > 0:
                    near = cross[(cross > g[start - 1]) & (cross <= g[start])]
                    lo = float(near.max()) if near.size else lo
                if i < g.size:
                    near = cross[(cross >= g[i - 1]) & (cross < g[i])]
                    hi = float(near.min()) if near.size else hi
                out.append([lo, hi])
                start = None
        return out


def _scaled(parts: LoopParts, factors: np.ndarray) -> LoopParts:
    """One state's parts repeated with ``K_y`` times each factor (`n`)."""
    repeated = parts.rows(torch.zeros(len(factors), dtype=torch.long))
    f = torch.as_tensor(np.asarray(factors, dtype=float))[:, None]
    return replace(repeated, Ky=repeated.Ky * f)


def root_locus(m: Matrices, parts: LoopParts, gains: np.ndarray, *, gain_scale: float,
               scale: float) -> Locus:
    """The locus of one state (``m``, ``parts``: batch 1, built at ``gain_scale``) over
    ``gains`` (ascending, > 0) of ``gain_scale``; ``scale`` (rad/s): the stability
    tolerance ``SIGMA_TOL scale``."""
    gains = np.asarray(gains, dtype=float)

    def evaluate(g: np.ndarray) -> np.ndarray:
        g = np.asarray(g, dtype=float)
        p = _scaled(parts, g / gain_scale)
        mm = Matrices(*(X[[0] * len(g)] for X in (m.M, m.C, m.K)))
        return torch.linalg.eigvals(closed_loop(mm, p.feedback())).numpy()

    sweep = track(evaluate, gains, n_rigid=0)
    structure = sort_by_modulus(torch.linalg.eigvals(state_matrix(m)))[0].numpy()
    block = parts.block_poles()[0].numpy()
    names = _named(m, parts)
    labels = [_label(v, structure, block, names) for v in sweep.values[0]]
    tol = SIGMA_TOL * scale
    return Locus(sweep.params, sweep.values, labels, (structure, block),
                 crossings(evaluate, sweep.params, sweep.values, labels, tol), tol)


def _named(m: Matrices, parts: LoopParts) -> tuple[np.ndarray, list[str]] | None:
    """The structure's poles with their names (``rigid``, ``bending k``, ``slosh k``,
    numbered by modulus within their kind) where the plant names its coordinates
    (:func:`fem.flight.loop.residues.residues`' kinds); None otherwise."""
    from fem.flight.loop.residues import residues

    r = residues(m, parts)
    if r.kinds is None:
        return None
    poles, kinds = r.poles[0].numpy(), r.kinds[0]
    names = [""] * poles.size
    for kind in set(kinds):
        cols = np.flatnonzero(kinds == kind)
        cols = cols[np.argsort(np.abs(poles[cols]), kind="stable")]
        for rank, j in enumerate(cols):
            names[j] = "rigid" if kind == "rigid" else f"{kind} {rank // 2 + 1}"
    return poles, names


def _label(value: complex, structure: np.ndarray, block: np.ndarray,
           named: tuple[np.ndarray, list[str]] | None = None) -> str:
    """What the branch starting at ``value`` leaves: the nearest open-loop pole (by the
    plant's names where it has them, else the four smallest rigid and the rest bending
    pairs by modulus)."""
    d_s = np.abs(structure - value)
    d_b = np.abs(block - value) if block.size else np.array([np.inf])
    if d_b.min() < d_s.min():
        return "block"
    if named is not None:
        poles, names = named
        return names[int(np.argmin(np.abs(poles - value)))]
    j = int(np.argmin(d_s))
    return "rigid" if j < N_RIGID else f"bending {(j - N_RIGID) // 2 + 1}"


def _zero_real(lo: float, hi: float, re_lo: float, re_hi: float) -> float:
    """Where the real part is zero: the bracket (narrowed on ``Re = tol``, the stability
    tolerance) extended by a secant step to ``Re = 0``, kept within 1e-3 of the
    bracket (a branch touching the axis tangentially: the bracket's middle)."""
    mid = 0.5 * (lo + hi)
    if re_hi == re_lo:
        return mid
    g = lo - re_lo * (hi - lo) / (re_hi - re_lo)
    return g if abs(g - mid) <= 1e-3 * hi else mid


def crossings(evaluate, gains: np.ndarray, values: np.ndarray, labels: list[str],
              tol: float) -> list[dict]:
    """Every gain where a tracked branch's real part passes ``tol`` (upper half plane and
    the real axis), bisected on the gain with the branches matched to the bracket's
    left end: ``[{"gain", "frequency", "branch", "direction"}]`` by gain (a branch
    unstable at the first gain: ``unstable_at_start`` there)."""
    above = values.real > tol
    out = [{"gain": float(gains[0]), "frequency": float(abs(values[0, j].imag)),
            "branch": labels[j], "direction": "unstable_at_start"}
           for j in np.flatnonzero(above[0] & (values[0].imag >= -tol))]
    for i, j in zip(*np.nonzero(above[1:] != above[:-1]), strict=True):
        if values[i, j].imag < -tol:
            continue  # the conjugate's twin is reported
        lo, hi, left, right = float(gains[i]), float(gains[i + 1]), values[i], values[i + 1]
        side = bool(above[i, j])
        while hi - lo > XTOL * hi:
            mid = 0.5 * (lo + hi)
            v = evaluate(np.array([mid]))
            order, _ = match_batch(left[None], v)
            v = v[0, order[0]]
            if (v[j].real > tol) == side:
                lo, left = mid, v
            else:
                hi, right = mid, v
        out.append({"gain": _zero_real(lo, hi, left[j].real, right[j].real),
                    "frequency": float(abs(left[j].imag)), "branch": labels[j],
                    "direction": "into_lhp" if side else "into_rhp"})
    return sorted(out, key=lambda c: c["gain"])
