"""The eigen-solution itself, one run (docs/performance.md, "The eigen-solution"): the
same batch of reduced state matrices (the onset search's: the default vehicle's
16-mode reduced route at flight states along its trajectory, and its 8- and 24-mode
ones) through PyTorch's ``torch.linalg.eigvals``, NumPy's ``eigvals``, SciPy's LAPACK
drivers (``dgeev`` without vectors; ``dgehrd`` to Hessenberg form, then ``dgeev`` of
that form: SciPy wraps no ``dhseqr``) and SciPy's real Schur form (``dgees``);
the cost per matrix against the size, one thread, best of ``--repeats``, and the
largest difference of each route's eigenvalues from PyTorch's (sorted).

Usage: python benchmarks/eigen.py [--json] [--states N] [--repeats N]
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parents[1]))

import numpy as np
import torch

torch.set_num_threads(1)


def state_matrices(k: int, states: int) -> np.ndarray:
    """The onset search's reduced state matrices (`states x 2k x 2k`) of the default
    vehicle with ``k`` stationary modes, at ``states`` Mach numbers up to 2.5."""
    from fem.eigen import state_matrix
    from fem.flight.ascent.parameters import Parameters
    from fem.flight.ascent.states import trajectories
    from fem.flight.definition.vehicle import default_vehicle
    from fem.flight.search.solver import Solver

    v = default_vehicle()
    p = Parameters().resolved(v.chamber_pressure)
    solver = Solver(v, "reduced", k)
    mach = np.linspace(0.05, 2.5, states)
    m, _, _ = solver.open_loop(p, trajectories(v, p), np.zeros(states, int), mach)
    return state_matrix(m).numpy()


def routes() -> dict:
    import scipy.linalg

    def hessenberg(a):  # dgehrd, then dgeev of the Hessenberg form (SciPy wraps no dhseqr)
        return _geev(scipy.linalg.hessenberg(a, check_finite=False))

    return {
        "torch.linalg.eigvals (dgeev)": lambda A: torch.linalg.eigvals(torch.as_tensor(A)).numpy(),
        "numpy.linalg.eigvals (dgeev)": lambda A: np.linalg.eigvals(A),
        "scipy dgeev, no vectors": lambda A: np.stack([_geev(a) for a in A]),
        "scipy dgehrd, then dgeev of H": lambda A: np.stack([hessenberg(a) for a in A]),
        "scipy real Schur (dgees)": lambda A: np.stack([_schur(a) for a in A]),
    }


def _geev(a):
    from scipy.linalg import lapack

    wr, wi, *_ = lapack.dgeev(a, compute_vl=0, compute_vr=0)
    return wr + 1j * wi


def _schur(a):
    import scipy.linalg

    t = scipy.linalg.schur(a, output="real", check_finite=False)[0]
    return scipy.linalg.eigvals(t, check_finite=False)


def main() -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--states", type=int, default=256)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    rows = []
    for k in (8, 16, 24):
        A = state_matrices(k, args.states)
        reference = np.sort_complex(torch.linalg.eigvals(torch.as_tensor(A)).numpy())
        for name, route in routes().items():
            best = np.inf
            for _ in range(args.repeats):
                start = time.perf_counter()
                values = route(A)
                best = min(best, time.perf_counter() - start)
            diff = np.abs(np.sort_complex(values) - reference).max() / np.abs(reference).max()
            rows.append({"modes": k, "size": 2 * k, "route": name,
                         "us_per_matrix": 1e6 * best / A.shape[0],
                         "largest_difference": float(diff)})
    if not args.json:
        print(f"{'size':>5} {'route':<32} {'us per matrix':>14} {'vs torch':>10}")
        for r in rows:
            print(f"{r['size']:>5} {r['route']:<32} {r['us_per_matrix']:>14.1f} "
                  f"{r['largest_difference']:>10.1e}")
    result = {"states": args.states, "rows": rows}
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
