"""Assembly and eigen-solution benchmark (issue 2 targets), one thread, one run.

256 flight states of a 56-element free-free beam with every term on (the paper's
two-stage vehicle geometry, spec section 7, under synthetic flight loads):

(a) batched assembly vs the plain loop assembly           target >= 50x faster
(b) batched assembly + eigenvalues vs eigenvalues alone   target: assembly adds <= 20 %
(c) reduced basis (k = 24) vs full eigen-solution         target >= 20x faster,
    six lowest elastic eigenvalues within 1e-4 relative. "Six lowest elastic": after
    the four rigid-body eigenvalues, the six lowest by modulus with Im >= 0 (one per
    conjugate pair), chosen on the plain reduced values. The reduced path builds the
    basis, assembles directly in it (no `ndof x ndof` matrices) and applies the
    modal-truncation correction to those six; the plain Galerkin values are reported
    beside it, for k = 24, 32, 48.

Flight states: speeds uniform in 20..950 m/s (Mach 0.06..2.8), thrust 4.5..5.5 MN,
nose drag, normal force on the nose cone, burning stage 1, structural damping.

Timing: best of several calls. The paths of (b) and (c) take turns in five rounds,
so that a load burst on the shared machine falls on all of them alike.

Usage: python benchmarks/assembly.py [--json] [--states N]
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

sys.path.insert(0, str(Path(__file__).parents[1]))  # the loop oracle lives in tests/

import numpy as np
import torch

from fem.assembly import Loads, Properties, assemble, element_system
from fem.eigen import ReducedBasis, eigenvalues, state_matrix
from fem.matrices import DTYPE
from fem.mesh import Mesh, Segment
from fem.stability import rigid_mask
from fem.terms import ALL_TERMS
from tests.oracle import loop_assemble

torch.set_num_threads(1)

# (length/l, elements, E/rho, I2/A) from the nose, l = 40 m (spec section 7)
TABLE2 = [(0.01, 1, 2.5e7, 0.0625), (0.01, 1, 2.5e7, 0.1875), (0.02, 1, 2.5e7, 0.4202),
          (0.02, 1, 2.5e7, 0.8008), (0.04, 2, 2.5e7, 1.3039), (0.45, 25, 2.564e7, 0.9744),
          (0.45, 25, 2.564e7, 0.9744)]


def paper_beam() -> Mesh:
    segments = []
    for frac, n, e_rho, i_a in TABLE2:
        rhoA = 546.0 * np.sqrt(i_a / 0.9744)
        segments.append(Segment(frac * 40.0, n, rhoA * e_rho * i_a, rhoA, rhoA * i_a,
                                float(np.sqrt(2 * i_a))))
    return Mesh(tuple(segments), p=3)


def flight_states(mesh: Mesh, n: int, rng: np.random.Generator) -> tuple[Properties, Loads]:
    c = rng.uniform(20.0, 950.0, n)
    ft = rng.uniform(4.5e6, 5.5e6, n)
    q = 0.5 * 1.225 * np.exp(-c / 900.0) * c**2
    fs = 0.3 * q * np.pi * 1.396**2
    x = mesh.x_quad[None]
    P = fs[:, None, None] + (ft - fs)[:, None, None] * x / mesh.length
    dCN = np.where(x < 2.4, 2 * np.pi * 1.615**2 / 2.4 * 2 * x / 2.4, 0.0)
    t = lambda a: torch.as_tensor(a, dtype=DTYPE)  # noqa: E731
    props = Properties.of_mesh(mesh, n)
    burn = torch.as_tensor(mesh.x_nodes[:-1] >= 22.0, dtype=DTYPE).expand(n, -1)
    props = Properties(props.EI, props.rhoA, props.rhoI, -50.0 * burn, -50.0 * 0.9744 * burn)
    loads = Loads(speed=t(c), acceleration=t(ft / 2.15e4), dynamic_pressure=t(q), thrust=t(ft),
                  nose_force=t(fs), axial_force=t(P), normal_force_slope=t(dCN).expand(n, -1, -1))
    return props, loads


def timed(func, repeat: int = 3, budget: float = 1.0):
    """Best time of ``func`` over at least ``repeat`` calls and ``budget`` seconds of
    calls, and its result."""
    best, result, spent, calls = np.inf, None, 0.0, 0
    while calls < repeat or spent < budget:
        start = time.perf_counter()
        result = func()
        elapsed = time.perf_counter() - start
        best, spent, calls = min(best, elapsed), spent + elapsed, calls + 1
    return best, result


def interleaved(calls: dict, rounds: int = 5, budget: float = 0.4) -> tuple[dict, dict]:
    """Best time and last result of each of ``calls`` (name -> function), the calls
    taking turns for ``rounds`` rounds, each at least ``budget`` seconds a round: the
    ratios between them then see the same load of the shared machine."""
    best = dict.fromkeys(calls, np.inf)
    results = {}
    for _ in range(rounds):
        for name, func in calls.items():
            t, results[name] = timed(func, repeat=1, budget=budget)
            best[name] = min(best[name], t)
    return best, results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--states", type=int, default=256)
    args = parser.parse_args()
    rng = np.random.default_rng(2026)
    mesh = paper_beam()
    props, loads = flight_states(mesh, args.states, rng)
    zeta = 0.05 / (4 * np.pi)

    t_batch, m = timed(lambda: assemble(mesh, props, loads, zeta=zeta))

    def loop() -> None:
        for b in range(args.states):
            pr = {k: getattr(props, k)[b].numpy() for k in ("EI", "rhoA", "rhoI",
                                                            "rhoA_dot", "rhoI_dot")}
            P0, P1 = float(loads.nose_force[b]), float(loads.thrust[b])
            ld = {"c": float(loads.speed[b]), "cdot": float(loads.acceleration[b]),
                  "q": float(loads.dynamic_pressure[b]), "f_t": P1, "f_s": P0,
                  "P": lambda x, a=P0, b=P1: a + (b - a) * x / mesh.length,
                  "dCN": lambda x: 2 * np.pi * 1.615**2 / 2.4 * 2 * x / 2.4 if x < 2.4 else 0.0}
            loop_assemble(mesh, pr, ld, set(ALL_TERMS), zeta=zeta)
    t_loop, _ = timed(loop, repeat=1, budget=0.0)

    A = state_matrix(m)

    def reduced(k: int, corrected: bool):
        def run():
            basis = ReducedBasis.of_beam(mesh, props, k)
            system = element_system(mesh, props, loads, zeta=zeta)
            if not corrected:
                return eigenvalues(system.project(basis.Phi))
            return basis.solve(system, count=6)
        return run

    times, out = interleaved({
        "eig": lambda: torch.linalg.eigvals(A),
        "pipeline": lambda: eigenvalues(assemble(mesh, props, loads, zeta=zeta)),
        "corrected": reduced(24, corrected=True), "plain": reduced(24, corrected=False),
        **{f"plain {k}": reduced(k, corrected=False) for k in (32, 48)}})
    t_eig, t_pipeline, full = times["eig"], times["pipeline"], out["pipeline"]

    def errors(red: torch.Tensor, plain: torch.Tensor) -> np.ndarray:
        """Relative errors of the six lowest elastic eigenvalues (Im >= 0, after the rigid
        ones) of every state; chosen on the plain values, ``red`` is index-aligned."""
        full_np, red_np, plain_np = full.numpy(), red.numpy(), plain.numpy()
        out = []
        for b in range(args.states):
            rigid = rigid_mask(plain_np[b], mesh.n_rigid)
            elastic = [j for j in np.argsort(np.abs(plain_np[b]), kind="stable")
                       if not rigid[j] and plain_np[b, j].imag >= 0][:6]
            for j in elastic:
                nearest = full_np[b][np.argmin(np.abs(full_np[b] - red_np[b, j]))]
                out.append(abs(red_np[b, j] - nearest) / abs(nearest))
        return np.array(out)

    t_reduced, solution = times["corrected"], out["corrected"]
    err24 = errors(solution.corrected, solution.values)
    worst = float(err24.max())
    t_plain, plain = times["plain"], out["plain"]
    err_plain = errors(plain, plain)
    by_k = [(k, t_pipeline / times[f"plain {k}"],
             float(errors(out[f"plain {k}"], out[f"plain {k}"]).max())) for k in (32, 48)]

    result = {"assembly_speedup": t_loop / t_batch,
              "assembly_overhead": t_pipeline / t_eig - 1.0,
              "reduced_speedup": t_pipeline / t_reduced,
              "reduced_max_rel_error": worst,
              "reduced_median_rel_error": float(np.median(err24)),
              "uncorrected": {"speedup": t_pipeline / t_plain,
                              "max_rel_error": float(err_plain.max()),
                              "median_rel_error": float(np.median(err_plain))},
              "uncorrected_by_k": [{"k": k, "speedup": sp, "max_rel_error": err}
                                   for k, sp, err in by_k]}
    rows = [
        ("(a) loop assembly / batched assembly", f"{t_loop:.3f} s / {t_batch * 1e3:.1f} ms",
         f"{result['assembly_speedup']:.0f}x", ">= 50x"),
        ("(b) assembly + eig vs eig alone", f"{t_pipeline:.3f} s / {t_eig:.3f} s",
         f"+{100 * result['assembly_overhead']:.1f} %", "<= 20 %"),
        ("(c) full / reduced (k = 24, corrected)", f"{t_pipeline:.3f} s / {t_reduced:.3f} s",
         f"{result['reduced_speedup']:.0f}x", ">= 20x"),
        ("(c) six lowest elastic, max rel. error", "", f"{worst:.1e}", "<= 1e-4"),
        ("(c) six lowest elastic, median rel. error", "", f"{np.median(err24):.1e}", ""),
        ("    uncorrected k = 24: speedup", f"{t_pipeline:.3f} s / {t_plain:.3f} s",
         f"{t_pipeline / t_plain:.0f}x", ""),
        ("    uncorrected k = 24: max, median error", "",
         f"{err_plain.max():.1e} {np.median(err_plain):.1e}", ""),
        *((f"    uncorrected k = {k}: speedup, max error", "", f"{sp:.0f}x {err:.1e}", "")
          for k, sp, err in by_k),
    ]
    if args.json:
        print(json.dumps(result))
        return
    print(f"{args.states} flight states, {mesh.n_elem} elements, p = {mesh.p}, "
          f"{mesh.ndof} dofs, one thread")
    print(f"{'measure':<40} {'times':<24} {'result':>10}  target")
    for r in rows:
        print(f"{r[0]:<40} {r[1]:<24} {r[2]:>10}  {r[3]}")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
