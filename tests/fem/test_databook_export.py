"""A segment vehicle's own data book (fem.flight.databook.export) read back: the margins
of the reduced route, exactly where its matrices are a free beam's (the split into the
rigid body and modes exact), converging as modes are added; with every term the
neglected couplings' cost is measured in docs/validation.md, not asserted here."""

import numpy as np
import pytest
import torch

from fem.flight.ascent.parameters import Parameters
from fem.flight.ascent.states import trajectories
from fem.flight.databook.export import databook_of
from fem.flight.databook.plant import DataBook
from fem.flight.databook.spec import databook_spec
from fem.flight.databook.studies import book_margins
from fem.flight.definition.vehicle import load_vehicle
from fem.flight.loop.control import centre_of_mass
from fem.flight.loop.trajectory_margins import MARGINS, trajectory_margins
from fem.flight.search.solver import Solver

BEAM = ("M_T", "M_R", "K_E", "C_s")


@pytest.fixture(scope="module")
def reference():
    v = load_vehicle("default-controlled")
    p = Parameters().resolved(v.chamber_pressure).take([0])
    book = databook_of(v, points=4, modes=14, terms=BEAM)
    mach = np.array([[fp["mach"] for fp in book["flight_points"]]])
    return v, trajectory_margins(Solver(v, "reduced", 16, BEAM, loop=True), p, mach)


def margins_of(book: dict) -> dict:
    book = DataBook(databook_spec(book))
    r = book_margins(book)
    out = {name: r.shaped(name)[0] for name in MARGINS}
    out["bending"] = r.shaped("bending_margin")[0][:, :min(3, book.n_modes)]
    return out


def difference(a: dict, b) -> float:
    """The largest difference of any margin, where both have it."""
    worst = 0.0
    for name in [*MARGINS, "bending"]:
        x = a[name]
        y = (b.shaped(name)[0] if name != "bending"
             else b.shaped("bending_margin")[0][:, :x.shape[1]])  # the modes the book has
        both = np.isfinite(x) & np.isfinite(y)
        assert (np.isfinite(x) == np.isfinite(y)).all(), name  # the same crossovers exist
        worst = max(worst, float(np.abs(x[both] - y[both]).max(initial=0.0)))
    return worst


def test_the_free_beams_book_gives_the_reduced_routes_margins(reference):
    """Every one of the basis' 14 elastic modes in the book: the same loop up to
    round-off (the modal transformation and two eigen-solutions: 1e-6 dB or degree)."""
    v, fe = reference
    book = databook_of(v, points=4, modes=14, terms=BEAM)
    assert difference(margins_of(book), fe) < 1e-6


def test_truncating_the_book_converges(reference):
    """Fewer modes: the margins move by less as modes are added, and by little with four
    (the modes left out lie above 1000 rad/s, where the loop is far below 0 dB)."""
    v, fe = reference
    errors = [difference(margins_of(databook_of(v, points=4, modes=n, terms=BEAM)), fe)
              for n in (2, 4, 8)]
    assert errors[0] > errors[1] > errors[2]
    assert errors[1] < 0.05


def test_the_books_numbers_in_lvstab_units():
    """The book's rigid coefficients are the schedule's own projections (mu_c = g / J),
    each mode is normalised to a unit gimbal displacement, and the first bending
    frequency at lift-off is the vehicle's at rest (71.2 rad/s, lvstab vehicle show;
    the lift-off state's propellant and thrust shift it by 0.3 %)."""
    v = load_vehicle("default-controlled")
    book = databook_of(v, points=2, modes=2, terms=BEAM)
    fp = book["flight_points"][0]
    assert fp["mu_c"] > 0 and abs(fp["mu_alpha"]) < 1e-6
    assert all(m["gimbal_displacement"] == pytest.approx(1.0) for m in fp["modes"])
    assert fp["modes"][0]["frequency"] == pytest.approx(71.22, rel=5e-3)


def test_the_books_rigid_coefficients_with_every_term_are_the_vehicles_rigid_pitch():
    """With every term (thrust, aerodynamics: ``mu_alpha`` from about 0 at lift-off to
    66 1/s^2 at Mach 2.8), the book's ``mu_alpha``, ``mu_c`` at its states are the
    segment vehicle's own rigid pitch, ``-k / J`` and ``g / J`` of the loop parts
    (:func:`fem.flight.loop.control.assemble`'s projections) at the same Mach numbers: on the
    reduced route the book is read from to 1e-10 (the same matrices, projected by
    other code), on the full model within the projection's round-off bound ``n eps
    |phi|^T |K| |phi| / J`` (the rigid pitch lies in the basis' span, so the reduced
    projection is exact)."""
    v = load_vehicle("default-controlled")
    book = databook_of(v, points=4, modes=2)
    mach = np.array([fp["mach"] for fp in book["flight_points"]])
    mu_alpha = np.array([fp["mu_alpha"] for fp in book["flight_points"]])
    mu_c = np.array([fp["mu_c"] for fp in book["flight_points"]])
    assert mu_alpha[-1] > 10 and mu_alpha.min() >= 0  # the aerodynamic terms are there
    p = Parameters().resolved(v.chamber_pressure).take([0])
    traj = trajectories(v, p)
    rows = np.zeros(mach.size, dtype=int)
    for method in ("reduced", "full"):
        solver = Solver(v, method, loop=True)
        m, parts, state = solver.loop_parts(p, traj, rows, mach)
        J, k, g = (parts.rigid[name].numpy() for name in ("J", "k", "g"))
        if method == "reduced":
            tol_alpha = tol_c = 1e-10 * np.abs(mu_alpha).max()
        else:
            x_cg = torch.as_tensor(centre_of_mass(v, state))
            phi = (x_cg[:, None] * torch.as_tensor(solver.loop.translation)[None]
                   + torch.as_tensor(solver.loop.rotation)[None]).abs()
            size = (phi[:, None, :] @ m.K.abs() @ phi[:, :, None])[:, 0, 0].numpy() / J
            tol_alpha = m.K.shape[-1] * np.finfo(float).eps * size
            tol_c = 1e-10 * mu_c
        assert np.all(np.abs(mu_alpha - (-k / J)) <= tol_alpha), method
        assert np.all(np.abs(mu_c - g / J) <= tol_c), method
