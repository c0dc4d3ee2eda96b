"""The validation suite: analytic and published references (spec section 8).

Each case builds an ordinary case file (the same path the command line uses), runs
the analysis and compares with ``fem/data/references.yaml``. Tolerances there are set
by the precision of each reference.
"""

import copy
from dataclasses import asdict, dataclass
from functools import lru_cache
from importlib import resources

import numpy as np
import yaml

from fem.case import Case
from fem.critical import critical_parameter
from fem.stability import rigid_mask


@lru_cache(maxsize=1)
def references() -> dict:
    """The published and analytic reference values (``fem/data/references.yaml``)."""
    return yaml.safe_load(resources.files("fem").joinpath("data/references.yaml").read_text())


@dataclass(frozen=True)
class Result:
    """One validation case.

    A ``value`` case passes when ``rel_error`` (relative to the
    reference) is within the reference's tolerance; a ``bound`` case when ``computed``
    stays below ``reference`` (its ``rel_error`` is ``None``).
    """

    name: str
    reference: float
    computed: float
    rel_error: float | None
    passed: bool
    kind: str = "value"

    def as_dict(self) -> dict:
        """The case as a JSON-ready mapping (``passed`` as ``pass``)."""
        d = asdict(self)
        d["pass"] = d.pop("passed")
        return d


def bound(name: str, limit: float, computed: float) -> Result:
    """A case that passes when ``computed < limit``."""
    return Result(name, float(limit), float(computed), None, bool(computed < limit), "bound")


def unit_beam(elements: int = 40, p: int = 3, nose: str = "free", tail: str = "free",
              **loads: object) -> dict:
    """Case dictionary of a uniform unit beam (``EI = rhoA = l = 1``), output non-dimensional."""
    return {
        "beam": {"p": p, "segments": [{"length": 1.0, "elements": elements, "EI": 1.0,
                                       "rhoA": 1.0, "rhoI": 0.0}],
                 "ends": {"nose": nose, "tail": tail}},
        "loads": dict(loads),
        "output": {"nondimensional": True},
    }


THRUST = {"axial_force": {"nose": 0.0, "tail": 1.0}, "follower": {"nose": 0.0, "tail": 1.0}}


def _result(name: str, reference: float, computed: float, tolerance: float) -> Result:
    rel = abs(computed - reference) / abs(reference)
    return Result(name, float(reference), float(computed), float(rel), bool(rel <= tolerance))


def elastic_frequencies(case: Case, count: int) -> np.ndarray:
    """The ``count`` lowest elastic frequencies ``|omega|`` (output units) of a case."""
    values = case.eigenvalues()
    values = values[~rigid_mask(values, case.mesh.n_rigid)]
    upper = values[values.imag > 0]
    return np.sort(np.abs(upper.imag))[:count]


def free_free() -> list[Result]:
    """Free-free beam frequencies against the analytic ``(beta L)^2`` values."""
    ref = references()["free_free"]
    computed = elastic_frequencies(Case.from_dict(unit_beam(40, p=5)), 4)
    return [_result(f"free-free mode {i + 1}", r, c, ref["tolerance"])
            for i, (r, c) in enumerate(zip(ref["values"], computed, strict=True))]


def table1() -> list[Result]:
    """The paper's Table 1 frequencies of the nonuniform beam."""
    ref = references()["table1"]
    out = []
    for q, first, second in zip(ref["q_over_pi2"], ref["first"], ref["second"], strict=True):
        data = copy.deepcopy(unit_beam(50))
        data["loads"] = {"axial_force": {"nose": 0.0, "tail": q * np.pi**2},
                         "follower": {"nose": 0.0, "tail": q * np.pi**2}}
        w = elastic_frequencies(Case.from_dict(data), 2)
        out += [_result(f"Table 1 Q/pi^2={q:g} mode 1", first, w[0], ref["tolerance"]),
                _result(f"Table 1 Q/pi^2={q:g} mode 2", second, w[1], ref["tolerance"])]
    return out


def critical(data: dict, vary: str, lo: float, hi: float) -> float:
    """The critical value of ``vary`` in ``[lo, hi]`` for a case mapping."""
    case = Case.from_dict(data)
    crit, _ = critical_parameter(case.evaluator(vary), lo, hi, n_rigid=case.mesh.n_rigid)
    return crit.value


def coalescence() -> Result:
    """Follower-thrust flutter of the free-free beam (Beal's coalescence load)."""
    ref = references()["coalescence"]
    q = critical(unit_beam(40, p=5, **THRUST), "load", 100, 120) / np.pi**2
    return _result("Table 1 coalescence Q/pi^2", ref["q_over_pi2"], q, ref["tolerance"])


def beck() -> Result:
    """Beck's column: the clamped-free beam under a tip follower force."""
    ref = references()["beck"]
    data = unit_beam(20, p=5, nose="clamped", axial_force=1.0, follower={"tail": 1.0})
    return _result("Beck's column P l^2/EI", ref["value"], critical(data, "load", 15, 25),
                   ref["tolerance"])


def moving_beam() -> Result:
    """Divergence of the pinned-pinned beam under axial flow (``pi`` critical speed)."""
    ref = references()["moving_beam"]
    data = unit_beam(20, p=5, nose="pinned", tail="pinned")
    return _result("moving beam divergence speed", ref["value"],
                   critical(data, "speed", 1, 5), ref["tolerance"])


def euler() -> Result:
    """Euler buckling of the pinned-pinned column (``pi^2``)."""
    ref = references()["euler"]
    data = unit_beam(20, p=5, nose="pinned", tail="pinned", axial_force=1.0)
    return _result("Euler buckling P l^2/EI", ref["value"], critical(data, "load", 5, 15),
                   ref["tolerance"])


def convergence_errors(elements: list[int], degrees: list[int], mode: int = 4
                       ) -> tuple[np.ndarray, np.ndarray]:
    """``(ndof, relative error)`` of free-free mode ``mode`` over meshes x degrees."""
    exact = references()["free_free"]["values"][mode - 1]
    dofs, errors = [], []
    for n in elements:
        for p in degrees:
            case = Case.from_dict(unit_beam(n, p=p))
            dofs.append(case.mesh.ndof)
            errors.append(abs(elastic_frequencies(case, mode)[-1] / exact - 1))
    return np.array(dofs), np.array(errors)


def h_rate() -> Result:
    """Slope of log(error) against log(h) for Hermite cubics (expected 4)."""
    ref = references()["h_convergence"]
    elements = [4, 8, 16, 32]
    _, errors = convergence_errors(elements, [3])
    slope = -np.polyfit(np.log(elements), np.log(errors), 1)[0]
    return _result("h-convergence rate (p=3)", ref["rate"], slope, ref["tolerance"])


H_REFINED = ([2, 4, 8, 16, 32], [3])  # (elements, degrees) of the h-refined meshes
P_REFINED = ([2], [3, 4, 5, 6, 7, 8])  # and of the p-refined ones


def p_versus_h() -> Result:
    """Error per dof: p-refinement on 2 elements against h-refinement with p = 3.

    Bound: the h-refined error at the dof count of the p = 8 mesh (interpolated on the
    log-log line); computed: the p = 8 error there. Passes if p is smaller.
    """
    hd, he = convergence_errors(*H_REFINED)
    pd, pe = convergence_errors(*P_REFINED)
    fit = np.polyfit(np.log(hd), np.log(he), 1)
    h_error = float(np.exp(np.polyval(fit, np.log(pd[-1]))))
    return bound("p-refined error below h-refined at equal dofs", h_error, float(pe[-1]))


def run_all() -> list[Result]:
    """Every validation case, in the order of the table in ``docs/validation.md``."""
    return [*free_free(), *table1(), coalescence(), beck(), moving_beam(), euler(),
            h_rate(), p_versus_h()]
