"""Can a bound skip the march's full solves? One run (docs/performance.md, "A bound
between states").

The onset search solves every flight state of its 0.01 Mach grid. A search that
solved only every ``h`` Mach and skipped the states between would need a bound that
no branch reaches the imaginary axis at a skipped state. Two such bounds from a full
solve at ``M`` (eigenvalues ``lambda_i`` and eigenvectors ``V`` of the reduced state
matrix ``A(M)``), for the state ``A(M + d)``, each skipped state ``d = 0.01, 0.02, ...
< h``:

* Bauer-Fike: every eigenvalue of ``A(M + d)`` lies within ``kappa_2(V) ||A(M + d) -
  A(M)||_2`` of one of ``A(M)``;
* Gershgorin in the eigenbasis: with ``F = V^-1 A(M + d) V``, every eigenvalue lies
  in a disc of centre ``F_ii`` and radius ``sum_{k != i} |F_ik|`` (rows; or columns):
  a disc per eigenvalue, so a branch far from the others is bounded by its own
  couplings alone.

A skipped state is *certified* when every elastic eigenvalue's disc (the rigid-body
branches exempt, as in the onset search) lies in the left half-plane: generous (the
search also keeps the truncation correction's band), so a bound that certifies none
here certifies none in the search. Printed for the default vehicle (the onset
search's 16-mode reduced route, open loop) from Mach 0.05 to 1.25 (its onset is
1.053): per step ``h`` the share of skipped states certified, and for the first
bending pair its clearance from the axis ``-Re lambda`` beside the two radii after
one 0.01 step, how far the branch moved and how far from it the first-order
prediction ``F_ii`` lies (medians over the states).

Usage: python benchmarks/bounds.py [--json] [--steps H ...]
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parents[1]))

import numpy as np

GRID = 0.01  # the onset search's guaranteed spacing


def state_matrices(mach: np.ndarray) -> tuple[np.ndarray, int]:
    """The onset search's reduced state matrices of the default vehicle at ``mach``
    (`n x 2k x 2k`) and its rigid-body branches' count."""
    from fem.eigen import state_matrix
    from fem.flight.ascent.parameters import Parameters
    from fem.flight.ascent.states import trajectories
    from fem.flight.definition.vehicle import default_vehicle
    from fem.flight.search.solver import Solver

    v = default_vehicle()
    p = Parameters().resolved(v.chamber_pressure)
    solver = Solver(v)
    m, _, _ = solver.open_loop(p, trajectories(v, p), np.zeros(mach.size, int), mach)
    return state_matrix(m).numpy(), 2 * solver.n_rigid


def discs(A0: np.ndarray, A1: np.ndarray, rigid: int) -> dict:
    """The bounds of ``A1``'s eigenvalues from ``A0``'s eigen-decomposition: the
    Bauer-Fike radius, and per elastic eigenvalue (by modulus past the ``rigid`` ones)
    its Gershgorin centre and row and column radii."""
    lam, V = np.linalg.eig(A0)
    order = np.argsort(np.abs(lam))
    F = np.linalg.solve(V, A1 @ V)
    off = np.abs(F - np.diag(np.diag(F)))
    elastic = order[rigid:]
    return {"lam": lam[elastic], "centre": np.diag(F)[elastic],
            "row": off.sum(1)[elastic], "column": off.sum(0)[elastic],
            "bauer_fike": np.linalg.cond(V) * np.linalg.norm(A1 - A0, 2)}


def certified(d: dict) -> tuple[bool, bool]:
    """Whether every elastic disc lies left of the axis: Gershgorin (rows or columns),
    Bauer-Fike (its discs about ``A0``'s eigenvalues)."""
    gershgorin = min(np.max(d["centre"].real + d[side]) for side in ("row", "column")) < 0
    return bool(gershgorin), bool(np.max(d["lam"].real) + d["bauer_fike"] < 0)


def main() -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--steps", type=float, nargs="+", default=[0.02, 0.05])
    args = parser.parse_args()
    mach = np.round(np.arange(0.05, 1.25 + 1e-9, GRID), 10)
    A, rigid = state_matrices(mach)
    rows = []
    for h in args.steps:
        per = round(h / GRID)
        skipped = g_ok = bf_ok = 0
        for a in range(0, mach.size - per, per):
            for j in range(a + 1, a + per):  # the states a coarser march would skip
                g, b = certified(discs(A[a], A[j], rigid))
                skipped, g_ok, bf_ok = skipped + 1, g_ok + g, bf_ok + b
        rows.append({"step": h, "skipped_states": skipped, "gershgorin_certified": g_ok,
                     "bauer_fike_certified": bf_ok})
    first = []  # the first bending pair after one grid step
    for a in range(mach.size - 1):
        d = discs(A[a], A[a + 1], rigid)
        i = int(np.argmin(np.abs(d["lam"])))  # the lowest elastic eigenvalue
        values = np.linalg.eigvals(A[a + 1])
        moved = values[np.argmin(np.abs(values - d["centre"][i]))]  # the branch's next
        first.append((-d["lam"][i].real, d["row"][i], d["column"][i], d["bauer_fike"],
                      abs(d["lam"][i].imag), abs(moved - d["lam"][i]),
                      abs(moved - d["centre"][i])))
    clearance, row, column, bauer_fike, omega, moved, predicted = np.median(
        np.array(first), axis=0)
    result = {"mach": [float(mach[0]), float(mach[-1])], "grid": GRID, "steps": rows,
              "first_bending": {"omega": omega, "clearance": clearance,
                                "gershgorin_row": row, "gershgorin_column": column,
                                "bauer_fike": bauer_fike, "moved": moved,
                                "first_order_error": predicted}}
    if not args.json:
        print(f"{'step':>6} {'skipped':>8} {'Gershgorin':>11} {'Bauer-Fike':>11}")
        for r in rows:
            print(f"{r['step']:>6.2f} {r['skipped_states']:>8} "
                  f"{r['gershgorin_certified']:>11} {r['bauer_fike_certified']:>11}")
        print(f"first bending pair (omega {omega:.1f} rad/s) after one {GRID} step, medians "
              f"(1/s): clearance {clearance:.3f}, Gershgorin radius {row:.2f} (rows) "
              f"{column:.2f} (columns), Bauer-Fike {bauer_fike:.3g}; the branch moved "
              f"{moved:.4f}, the first-order prediction F_ii off by {predicted:.4f}")
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
