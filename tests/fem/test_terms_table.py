"""The term table (the paper's Table 3) against hand-integrated Hermite entries, signed.

The entries are restated here from the spec's section 3 integrands with the Hermite
shape functions written out (N_1 = 1 - 3 xi^2 + 2 xi^3, N_2 = L xi (1 - xi)^2, ...),
integrated exactly with numpy's polynomials, and compared with their signs: a sign
flipped in fem/terms.py and in the loop oracle alike still fails here.
"""

import numpy as np
import pytest
from numpy.polynomial import Polynomial as Poly

from fem.flight.ascent.parameters import Parameters
from fem.flight.ascent.states import flight_system, trajectories
from fem.flight.definition.atmosphere import SEA_LEVEL_SPEED_OF_SOUND as C0
from fem.flight.definition.vehicle import default_vehicle
from fem.flight.studies.sweep import term_table

XI = Poly([0.0, 1.0])


def hermite(L: float) -> list[Poly]:
    """The four Hermite cubics in xi, slope functions with their factor L."""
    return [1 - 3 * XI**2 + 2 * XI**3, L * XI * (1 - XI) ** 2, 3 * XI**2 - 2 * XI**3,
            L * (XI**3 - XI**2)]


def entry(L: float, a: int, b: int, i: int, j: int, weight: Poly | float = 1.0) -> float:
    """∫_0^L weight N_i^(a) N_j^(b) dx with derivatives in x (d/dx = d/dxi / L)."""
    N = hermite(L)
    f = N[i].deriv(a) * N[j].deriv(b) * weight if a or b else N[i] * N[j] * weight
    f = f * (L ** (1 - a - b))
    F = f.integ()
    return float(F(1.0) - F(0.0))


@pytest.fixture(scope="module")
def state():
    v = default_vehicle()
    p = Parameters().resolved(v.chamber_pressure)
    batch = flight_system(v, p, np.array([2.5]), trajectories(v, p))
    e = int(np.flatnonzero(v.burning)[0])
    rows = {r["term"]: r for r in term_table(v, 2.5).rows}
    return v, batch, e, rows


def test_every_term_entry_and_its_sign(state):
    v, batch, e, rows = state
    L = float(v.mesh.lengths[e])
    x0 = float(v.mesh.x_nodes[e])
    props, loads = batch.props, batch.loads
    EI, rhoA, rhoI = (float(getattr(props, n)[0, e]) for n in ("EI", "rhoA", "rhoI"))
    rhoA_dot, rhoI_dot = float(props.rhoA_dot[0, e]), float(props.rhoI_dot[0, e])
    c, cdot = float(loads.speed[0]), float(loads.acceleration[0])
    rhoA0, length = v.rhoA0[e], v.mesh.length
    K, C, M = rhoA0 * C0**2 / length, rhoA0 * C0, rhoA0 * length
    # P(x) is linear in this element (friction and inertia relief of constant rhoA);
    # its values at the element's quadrature points give the line exactly
    xq = v.mesh.x_quad[e]
    Pq = batch.loads.axial_force[0, e].numpy()
    slope, offset = np.polyfit((xq - x0) / L, Pq, 1)
    P = Poly([offset, slope])
    expected = {  # term: (entry (1-based), signed value as it enters its matrix, divisor)
        "M_T": ((1, 1), rhoA * entry(L, 0, 0, 0, 0), M),
        "M_R": ((1, 1), rhoI * entry(L, 1, 1, 0, 0), M),
        "K_E": ((1, 1), EI * entry(L, 2, 2, 0, 0), K),
        "K_I": ((1, 1), -rhoI * c**2 * entry(L, 2, 2, 0, 0), K),
        "K_A": ((1, 1), -rhoA * c**2 * entry(L, 1, 1, 0, 0), K),
        "K_w": ((1, 1), -entry(L, 1, 1, 0, 0, P), K),
        "K_a1": ((1, 1), rhoA * cdot * entry(L, 0, 1, 0, 0), K),
        "K_a2": ((1, 2), rhoI * cdot * entry(L, 1, 2, 0, 1), K),
        "C_1": ((1, 2), rhoA * c * (entry(L, 0, 1, 0, 1) - entry(L, 1, 0, 0, 1)), C),
        "C_2": ((1, 2), rhoI * c * (entry(L, 1, 2, 0, 1) - entry(L, 2, 1, 0, 1)), C),
        "C_rho": ((1, 1), rhoA_dot * entry(L, 0, 0, 0, 0) + rhoI_dot * entry(L, 1, 1, 0, 0), C),
        "K_nc1": ((3, 4), float(loads.thrust[0]), K),
    }
    for term, (where, value, divisor) in expected.items():
        row = rows[term]
        assert tuple(row["entry"]) == where, term
        assert row["value"] == pytest.approx(value / divisor, rel=1e-9), term
    # the signs the spec's table fixes, at this state (c, cdot > 0, P compressive)
    assert rows["K_I"]["value"] < 0 and rows["K_A"]["value"] < 0 and rows["K_w"]["value"] < 0
    assert rows["K_a1"]["value"] < 0  # rhoA cdot ∫ N_1 N_1' = -rhoA cdot / 2
    assert rows["C_rho"]["value"] < 0 and rows["K_nc1"]["value"] > 0
    # no lift on the cylindrical stage
    assert rows["K_AR"]["value"] == 0 and rows["C_AR"]["value"] == 0


def test_reversed_velocity_terms_flip_exactly_the_odd_ones():
    v = default_vehicle()
    paper = {r["term"]: r["value"] for r in term_table(v, 1.5).rows}
    flipped = {r["term"]: r["value"] for r in term_table(
        v.with_model({"velocity_terms": "reversed"}), 1.5).rows}
    for term, value in paper.items():
        sign = -1 if term in ("C_1", "C_2", "K_a1", "K_a2") else 1
        assert flipped[term] == pytest.approx(sign * value, rel=1e-12), term
    body = {r["term"]: r for r in term_table(v.with_model("body-frame"), 1.5).rows}
    assert not body["C_rho"]["on"] and body["C_rho"]["value"] == 0 and body["K_E"]["on"]
