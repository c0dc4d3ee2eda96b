"""The numbers the paper prints, beside the product's (the table in docs/validation.md).

Every row: what the paper states (its Table 1, the coalescence and its eigenvalue,
``Q/pi^2`` at maximum thrust, the Figure 6, 8 and 9 narrative, Table 3), the product's
value under the ``paper`` model form, their relative difference and a verdict:
``reproduced`` within the precision of the paper's printed digits, ``close`` within
5 %, ``differs`` beyond, ``not reproduced`` where the product shows no such event.
"""

from dataclasses import asdict, dataclass

import numpy as np

from fem.case import Case
from fem.flight.ascent.parameters import Parameters
from fem.flight.definition.vehicle import Vehicle, default_vehicle
from fem.flight.search.onset import onset_mach
from fem.flight.studies.sweep import (
    held_state,
    mach_sweep,
    stage1_element,
    term_divisors,
    thrust_sweep,
)
from fem.validation import elastic_frequencies, references, unit_beam

CLOSE = 0.05


@dataclass(frozen=True)
class PaperRow:
    """``paper``: the value as printed; ``product``: ours (``None``: no such event);
    ``precision``: relative, half a unit of the paper's last printed digit (or the
    spread its own sources give).
    """

    item: str
    paper: float
    product: float | None
    precision: float
    note: str = ""
    same_kind: bool = True  # False: the event happens, but of another kind

    @property
    def rel_diff(self) -> float | None:
        return None if self.product is None else abs(self.product - self.paper) / abs(self.paper)

    @property
    def verdict(self) -> str:
        d = self.rel_diff
        if d is None:
            return "not reproduced"
        if not self.same_kind:
            return "differs"
        return "reproduced" if d <= self.precision else "close" if d <= CLOSE else "differs"

    def as_dict(self) -> dict:
        return {**asdict(self), "rel_diff": self.rel_diff, "verdict": self.verdict}


def _digits(printed: str) -> float:
    """Half a unit of the last printed digit, relative to the value."""
    decimals = len(printed.split(".")[1]) if "." in printed else 0
    return 0.5 * 10.0**-decimals / abs(float(printed))


def table1_rows() -> list[PaperRow]:
    ref = references()["table1"]
    rows = []
    for q, first, second in zip(ref["q_over_pi2"], ref["first"], ref["second"], strict=True):
        data = unit_beam(50)
        data["loads"] = {"axial_force": {"nose": 0.0, "tail": q * np.pi**2},
                         "follower": {"nose": 0.0, "tail": q * np.pi**2}}
        w = elastic_frequencies(Case.from_dict(data), 2)
        for mode, value, ours in ((1, first, w[0]), (2, second, w[1])):
            rows.append(PaperRow(f"Table 1, Q/pi^2 = {q:g}, lambda*_{mode + 2} (imaginary)",
                                 value, float(ours), ref["tolerance"]))
    return rows


def coalescence_rows() -> list[PaperRow]:
    from fem.validation import THRUST, critical

    q = critical(unit_beam(40, p=5, **THRUST), "load", 100, 120) / np.pi**2
    data = unit_beam(50)
    q_row = 11.126  # the paper's Table 1 row of the coupled mode
    data["loads"] = {"axial_force": {"nose": 0.0, "tail": q_row * np.pi**2},
                     "follower": {"nose": 0.0, "tail": q_row * np.pi**2}}
    values = Case.from_dict(data).eigenvalues()
    coupled = values[np.argmax(values.real)]
    note = ("the real part grows as (Q - Q_c)^(1/2) past the coalescence, so it is "
            "sensitive to Q_c (ours 11.1138, the paper's 11.11)")
    return [PaperRow("Table 1, coalescence of bending modes 1 and 2, Q/pi^2", 11.11, q,
                     references()["coalescence"]["tolerance"]),
            PaperRow("Table 1, coupled mode at Q/pi^2 = 11.126: real part", 1.48,
                     float(abs(coupled.real)), _digits("1.48"), note),
            PaperRow("Table 1, coupled mode at Q/pi^2 = 11.126: imaginary part", 23.078,
                     float(abs(coupled.imag)), _digits("23.078"))]


def thrust_rows(vehicle: Vehicle) -> list[PaperRow]:
    EI = vehicle.mesh.element_values("EI")[-1]
    q_max = vehicle.liftoff_thrust() * vehicle.mesh.length**2 / EI / np.pi**2
    ts = thrust_sweep(vehicle, 500.0, velocity_terms=True)
    s = ts.sweep
    starts = [(a, kind) for j in np.flatnonzero(~s.rigid & (s.values[0].imag >= 0))
              for a, _, kind in s.intervals(j)[:1] if s.mode[j] == 3]
    third = starts[0][0] if starts else None
    return [
        PaperRow("Q/pi^2 at maximum thrust", 0.06, float(q_max), _digits("0.06"),
                 "5140 kN and EI = 1.364e10 N m^2 here; the paper: 5000 kN, 1.36e10"),
        PaperRow("Figure 6 (c = 500 m/s, velocity terms on): divergence from Q/pi^2", 4.0,
                 third, _digits("4.0"),
                 "here a flutter of bending mode 3 sets in at that thrust (on the 0.2 grid of "
                 "the sweep), not a divergence; bending modes 1 and 2 flutter from Q/pi^2 = "
                 f"{ts.critical:.3f} and 0.6", same_kind=False),
    ]


def mach_rows(vehicle: Vehicle, points: int = 111) -> list[PaperRow]:
    onset = onset_mach(vehicle, Parameters()).as_dict()
    sweep = mach_sweep(vehicle, n_points=points)
    s = sweep.sweep
    step = (s.params[-1] - s.params[0]) / (points - 1)
    first = [iv for j in sweep.branches() if s.mode[j] == 1 for iv in s.intervals(j)]
    second = [iv for j in sweep.branches() if s.mode[j] == 2 for iv in s.intervals(j)]
    divergence = [a for j in sweep.branches() if s.rigid[j] for a, _, kind in s.intervals(j)
                  if kind == "divergence"]
    end = float(s.params[-1])
    ends_early = first and first[0][1] < end - step / 2
    stays = f"here bending mode 1 flutters from the onset to the sweep's end (Mach {end:.2f})"
    return [
        PaperRow("Figure 8: first bending flutter from Mach", 1.03, onset["mach"],
                 _digits("1.03"), "the onset kernel; model form paper"),
        PaperRow("Figure 8: first bending flutter ends at Mach", 1.65,
                 first[0][1] if ends_early else None, _digits("1.65"), stays),
        PaperRow("Figure 9: first bending splits into two real roots at Mach", 1.70, None,
                 _digits("1.70"), stays),
        PaperRow("Figure 9: the real roots merge again at Mach", 2.31, None, _digits("2.31"),
                 stays),
        PaperRow("Figure 9: second bending flutter from Mach (to 3.0)", 2.60,
                 second[0][0] if second else None, _digits("2.60"),
                 "" if second else "here bending mode 2 stays stable to burnout"),
        PaperRow("Figure 8: the rigid-body flutter turns into divergence at Mach", 0.62,
                 float(divergence[0]) if divergence else None, _digits("0.62"),
                 f"on the {points}-point sweep grid (step {step:.3f})"),
    ]


# the paper's Table 3 (Mach 3.0): (term, 1-based row, column, printed value)
TABLE3 = (("K_E", 1, 1, "2.27e5"), ("K_I", 1, 1, "9514.9"), ("K_A", 1, 1, "2908.5"),
          ("K_w", 1, 1, "2.978"), ("K_nc1", 4, 3, "3.65"), ("K_a1", 1, 2, "0.03"),
          ("K_a2", 1, 1, "0.01"), ("C_1", 1, 2, "0.05"), ("C_2", 1, 2, "0.808"))


def table3_rows(vehicle: Vehicle) -> list[PaperRow]:
    from fem.assembly import element_matrices
    from fem.terms import TERMS

    props, loads, _ = held_state(vehicle, 3.0)  # past burnout: held there
    element, divisors = stage1_element(vehicle), term_divisors(vehicle)
    rows = []
    for name, i, j, printed in TABLE3:
        note = ""
        if name == "K_nc1":
            ours = float(loads.thrust[0]) / divisors["K"]
            note = "the tail element's entry (3, 4) here: row w(l), column w_x(l)"
        else:
            matrix = TERMS[name].matrix
            E = element_matrices(vehicle.mesh, props, loads, [name])[matrix][0, element]
            entry = abs(float(E[i - 1, j - 1]))
            ours = entry / divisors[matrix] if entry > 1e-12 * float(E.abs().max()) else 0.0
        if name == "K_w":
            note = "the paper's K_w1 + K_w2 (0.048 + 2.93); one term here"
        if name == "K_a2" and ours == 0:
            note = ("entry (1, 1) of rhoI cdot N'^T N'' is zero for the Hermite element "
                    "(N_1' vanishes at both nodes)")
        rows.append(PaperRow(f"Table 3 (Mach 3.0): {name}({i}, {j}), magnitude",
                             float(printed), ours if ours != 0 else None, _digits(printed),
                             note))
    return rows


def comparison(vehicle: Vehicle | None = None) -> list[PaperRow]:
    """Every row of the side-by-side table, for the default vehicle unless given."""
    vehicle = (vehicle or default_vehicle()).with_model("paper")
    return [*table1_rows(), *coalescence_rows(), *thrust_rows(vehicle), *mach_rows(vehicle),
            *table3_rows(vehicle)]
