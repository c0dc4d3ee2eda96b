"""Plain NumPy/SciPy loop assembly: the test oracle and benchmark baseline.

Written independently of :mod:`fem.assembly` and :mod:`fem.terms`: its own shape
functions, its own quadrature (SciPy), and each term's integrand and sign copied
literally from the spec's section 3 table, assembled one batch member, one element
and one quadrature point at a time. Slow by design; do not use it for production.
"""

import numpy as np
import scipy.linalg
from scipy.special import roots_legendre

from fem.mesh import Mesh


def _legendre_derivatives(k: int, t: float) -> tuple[float, float, float]:
    """``P_k(t), P_k'(t), P_k''(t)`` from the Legendre ODE-free power series."""
    coeffs = np.polynomial.legendre.leg2poly(np.eye(k + 1)[k])
    poly = np.polynomial.Polynomial(coeffs)
    return float(poly(t)), float(poly.deriv(1)(t)), float(poly.deriv(2)(t))


def shape_row(p: int, xi: float, L: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``N, N', N''`` (x-derivatives) at ``xi`` of an element of length ``L``."""
    N = [1 - 3 * xi**2 + 2 * xi**3, L * xi * (xi - 1) ** 2,
         3 * xi**2 - 2 * xi**3, L * (xi**3 - xi**2)]
    dN = [-6 * xi + 6 * xi**2, L * (3 * xi**2 - 4 * xi + 1),
          6 * xi - 6 * xi**2, L * (3 * xi**2 - 2 * xi)]
    ddN = [-6 + 12 * xi, L * (6 * xi - 4), 6 - 12 * xi, L * (6 * xi - 2)]
    for k in range(p - 3):
        # b = g(xi) P_k(2 xi - 1), g = xi^2 (1 - xi)^2
        g = xi**2 * (1 - xi) ** 2
        dg = 2 * xi * (1 - xi) ** 2 - 2 * xi**2 * (1 - xi)
        ddg = 2 * (1 - xi) ** 2 - 8 * xi * (1 - xi) + 2 * xi**2
        P, dP, ddP = _legendre_derivatives(k, 2 * xi - 1)
        dP, ddP = 2 * dP, 4 * ddP
        N.append(g * P)
        dN.append(dg * P + g * dP)
        ddN.append(ddg * P + 2 * dg * dP + g * ddP)
    return np.array(N), np.array(dN) / L, np.array(ddN) / L**2


def loop_assemble(mesh: Mesh, props: dict, loads: dict, terms: set[str], zeta: float = 0.0,
                  omega1: float | None = None, negated: frozenset[str] = frozenset()
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``M, C, K`` (`ndof x ndof`) of one beam, element by element.

    ``props``: arrays `n_elem` ``EI, rhoA, rhoI, rhoA_dot, rhoI_dot``. ``loads``: scalars
    ``c, cdot, q, f_t, f_s`` and callables ``P(x)``, ``dCN(x)``; optionally a follower
    ``f_i`` at node ``node_i`` (part of ``K_nc1``). Terms in ``negated`` enter with the
    opposite sign.
    """
    def sign(name: str) -> float:
        return -1.0 if name in negated else 1.0

    n = mesh.n_dof_full
    M, C, K, KE = (np.zeros((n, n)) for _ in range(4))
    xg, wg = roots_legendre(mesh.p + 2)
    xg, wg = (xg + 1) / 2, wg / 2
    if mesh.split_quadrature:  # one rule per element half
        xg, wg = np.concatenate([xg / 2, 0.5 + xg / 2]), np.concatenate([wg / 2, wg / 2])
    c, cdot, q = loads["c"], loads["cdot"], loads["q"]
    for e in range(mesh.n_elem):
        L, x0 = mesh.lengths[e], mesh.x_nodes[e]
        EI, rA, rI = props["EI"][e], props["rhoA"][e], props["rhoI"][e]
        rAd, rId = props["rhoA_dot"][e], props["rhoI_dot"][e]
        m, cc, k, ke = (np.zeros((mesh.n_local, mesh.n_local)) for _ in range(4))
        for xi, w in zip(xg, wg, strict=True):
            N, dN, ddN = shape_row(mesh.p, xi, L)
            x = x0 + xi * L
            P, dCN = loads["P"](x), loads["dCN"](x)
            dx = w * L
            ke += dx * EI * np.outer(ddN, ddN)
            if "M_T" in terms:
                m += sign("M_T") * dx * rA * np.outer(N, N)
            if "M_R" in terms:
                m += sign("M_R") * dx * rI * np.outer(dN, dN)
            if "K_E" in terms:
                k += sign("K_E") * dx * EI * np.outer(ddN, ddN)
            if "K_I" in terms:
                k -= sign("K_I") * dx * rI * c**2 * np.outer(ddN, ddN)
            if "K_A" in terms:
                k -= sign("K_A") * dx * rA * c**2 * np.outer(dN, dN)
            if "K_w" in terms:
                k -= sign("K_w") * dx * P * np.outer(dN, dN)
            if "K_a1" in terms:
                k += sign("K_a1") * dx * rA * cdot * np.outer(N, dN)
            if "K_a2" in terms:
                k += sign("K_a2") * dx * rI * cdot * np.outer(dN, ddN)
            if "C_1" in terms:
                cc += sign("C_1") * dx * rA * c * (np.outer(N, dN) - np.outer(dN, N))
            if "C_2" in terms:
                cc += sign("C_2") * dx * rI * c * (np.outer(dN, ddN) - np.outer(ddN, dN))
            if "K_AR" in terms:
                k += sign("K_AR") * dx * q * dCN * np.outer(N, dN)
            if "C_AR" in terms and c > 0:
                cc += sign("C_AR") * dx * q * dCN / c * np.outer(N, N)
            if "C_rho" in terms:
                cc += sign("C_rho") * dx * (rAd * np.outer(N, N) + rId * np.outer(dN, dN))
        dofs = mesh.element_dofs[e]
        for i in range(mesh.n_local):
            for j in range(mesh.n_local):
                M[dofs[i], dofs[j]] += m[i, j]
                C[dofs[i], dofs[j]] += cc[i, j]
                K[dofs[i], dofs[j]] += k[i, j]
                KE[dofs[i], dofs[j]] += ke[i, j]
    last = 2 * mesh.n_elem
    if "K_nc1" in terms:  # follower thrust along the tangent: force -f w_x at row w
        K[last, last + 1] += sign("K_nc1") * loads["f_t"]
        if loads.get("node_i") is not None:
            node = 2 * loads["node_i"]
            K[node, node + 1] += sign("K_nc1") * loads["f_i"]
    if "K_nc2" in terms:
        K[0, 1] -= sign("K_nc2") * loads["f_s"]
    keep = mesh.free
    M, C, K, KE = (X[np.ix_(keep, keep)] for X in (M, C, K, KE))
    if "C_s" in terms and zeta != 0:
        if omega1 is None:
            omega2 = scipy.linalg.eigh(KE, M, eigvals_only=True)
            omega1 = float(np.sqrt(omega2[mesh.n_rigid]))
        C = C + 2 * zeta / omega1 * KE
    return M, C, K


def loop_eigenvalues(M: np.ndarray, C: np.ndarray, K: np.ndarray) -> np.ndarray:
    """State-space eigenvalues by SciPy (LAPACK ``geev``), sorted by modulus."""
    n = M.shape[0]
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
    values = scipy.linalg.eigvals(A)
    return values[np.argsort(np.abs(values), kind="stable")]


def loop_onset(vehicle, params, mach: np.ndarray) -> dict:
    """Plain onset baseline for one sample, the kernel's definition on a dense grid: the
    loop assembly, the full model and SciPy eigenvalues at every point of ``mach``;
    branches followed by nearest neighbour; an elastic branch unstable at the first
    point gives that point (``at_start``), otherwise the first crossing, located by
    linear interpolation of ``sigma`` between the grid points around it.

    ``params``: :class:`fem.flight.ascent.parameters.Parameters` of one sample; the vehicle's model
    form decides the terms, their signs and the thrust split. Returns ``{"mach",
    "type", "censored", "at_start"}``.
    """
    from fem.flight.ascent.coefficients import follower_split
    from fem.flight.ascent.states import axial_force, trajectories
    from fem.flight.definition.aerodynamics import normal_force_slope
    from fem.stability import OMEGA_TOL, SIGMA_TOL, label_branches
    from fem.terms import ALL_TERMS

    p = params.resolved(vehicle.chamber_pressure)
    traj = trajectories(vehicle, p)
    state = traj.at_mach(np.asarray(mach))
    mesh = vehicle.mesh
    model = vehicle.model
    scale = float(p.stiffness_scale[0])
    omega1 = vehicle.omega1 * np.sqrt(scale)
    tail, closure = follower_split(vehicle, state)
    previous = None

    def kind(value: complex) -> str:
        return "flutter" if abs(value.imag) > OMEGA_TOL * omega1 else "divergence"

    for j, m in enumerate(mach):
        burned, mdot = state.burned[0, j], state.mass_flow[0, j]
        rhoA = vehicle.rhoA0 - burned / vehicle.burn_length * vehicle.burning
        rhoA_dot = -mdot / vehicle.burn_length * vehicle.burning
        props = {"EI": mesh.element_values("EI") * scale, "rhoA": rhoA,
                 "rhoI": rhoA * vehicle.I2_over_A, "rhoA_dot": rhoA_dot,
                 "rhoI_dot": rhoA_dot * vehicle.I2_over_A}
        one = type(state)(**{k: v if k == "fleet" else v[:, j : j + 1]
                             for k, v in vars(state).items()})
        loads = {"c": state.speed[0, j], "cdot": state.acceleration[0, j],
                 "q": state.dynamic_pressure[0, j], "f_t": tail[0, j],
                 "f_s": state.nose_drag[0, j],
                 "f_i": closure[0, j],
                 "node_i": vehicle.motor_front_node if model.consistent_thrust else None,
                 "P": lambda x, one=one: float(axial_force(vehicle, one, np.array([x]))[0, 0, 0]),
                 "dCN": lambda x: float(p.normal_force_scale[0] * normal_force_slope(
                     np.array([x]), vehicle.element_centres, vehicle.element_radii)[0])}
        values = loop_eigenvalues(*loop_assemble(mesh, props, loads, set(model.terms(ALL_TERMS)),
                                                 zeta=vehicle.zeta, omega1=omega1,
                                                 negated=model.negated))
        if previous is None:
            rigid, _, _ = label_branches(values, mesh.n_rigid)
            elastic = ~rigid
            unstable = elastic & (values.real > SIGMA_TOL * omega1)
            if unstable.any():
                col = np.flatnonzero(unstable)[np.argmax(values.real[unstable])]
                return {"mach": float(m), "type": kind(values[col]), "censored": False,
                        "at_start": True}
            current = values
        else:  # nearest neighbour continuation of every branch
            current = np.array([values[np.argmin(np.abs(values - v))] for v in previous])
            unstable = elastic & (current.real > SIGMA_TOL * omega1)
            if unstable.any():
                col = np.flatnonzero(unstable)[np.argmax(current.real[unstable])]
                s0 = previous[col].real - SIGMA_TOL * omega1
                s1 = current[col].real - SIGMA_TOL * omega1
                onset = mach[j - 1] + (m - mach[j - 1]) * (-s0 / (s1 - s0))
                return {"mach": float(onset), "type": kind(current[col]), "censored": False,
                        "at_start": False}
        previous = current
    return {"mach": float(mach[-1]), "type": None, "censored": True, "at_start": False}
