"""Analytic limit states with exact answers, and OpenTURNS' solution of the same
problems: a linear one in normal variables (exact ``Phi(-beta)``), a parabolic one (its
SORM answer in closed form, the exact one by quadrature) and a 2-D one with lognormal
inputs (exact: ``ln r - ln s`` is normal).
"""

import numpy as np
import openturns as ot
from scipy import integrate, stats

from uq.distributions import LogNormal
from uq.rare_events import LimitState
from uq.space import InputSpace


def linear(beta: float, d: int = 3) -> LimitState:
    """``g = beta - a.u`` with ``|a| = 1``: ``P_f = Phi(-beta)`` exactly."""
    a = np.arange(1.0, d + 1) / np.linalg.norm(np.arange(1.0, d + 1))
    return LimitState(lambda u: beta - u @ a, d,
                      lambda u: (beta - u @ a, np.tile(-a, (len(u), 1))))


def parabolic(beta: float, kappa: float) -> LimitState:
    """``g = beta - u_2 + kappa/2 u_1^2``: one main curvature ``kappa`` at ``(0, beta)``."""
    def values(u):
        return beta - u[:, 1] + 0.5 * kappa * u[:, 0] ** 2

    def gradient(u):
        return values(u), np.column_stack([kappa * u[:, 0], -np.ones(len(u))])

    return LimitState(values, 2, gradient)


def parabolic_exact(beta: float, kappa: float) -> float:
    """``P(u_2 > beta + kappa u_1^2 / 2)`` by quadrature over ``u_1``."""
    f = lambda x: stats.norm.pdf(x) * stats.norm.sf(beta + 0.5 * kappa * x**2)  # noqa: E731
    return integrate.quad(f, -np.inf, np.inf, epsabs=0, epsrel=1e-10)[0]


def ot_standard_event(formula: str, d: int):
    dist = ot.JointDistribution([ot.Normal(0.0, 1.0)] * d)
    names = [f"u{i}" for i in range(d)]
    y = ot.CompositeRandomVector(ot.SymbolicFunction(names, [formula]), ot.RandomVector(dist))
    return dist, ot.ThresholdEvent(y, ot.Less(), 0.0)


def ot_form(event, dist, sorm_too: bool = False):
    solver = ot.AbdoRackwitz()
    solver.setMaximumIterationNumber(200)
    solver.setStartingPoint(dist.getMean())  # FORM/SORM(solver, event): OpenTURNS >= 1.23
    algo = (ot.SORM if sorm_too else ot.FORM)(solver, event)
    algo.run()
    return algo.getResult()


def lognormal_space() -> InputSpace:
    return InputSpace(("r", "s"), (LogNormal(dist="lognormal", mean=7.0, std=0.7),
                                   LogNormal(dist="lognormal", mean=3.0, std=0.45)))


def lognormal_exact(space: InputSpace) -> float:
    """``P(r < s)``: ``ln r - ln s`` is normal."""
    (fr, fs) = space.frozen
    mu = np.log(fr.kwds["scale"]) - np.log(fs.kwds["scale"])
    sd = np.hypot(fr.kwds["s"], fs.kwds["s"])
    return float(stats.norm.cdf(-mu / sd))
