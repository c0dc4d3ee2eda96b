"""Flight states in a shared modal basis, as weighted sums of fixed parts.

Every term of :func:`fem.flight.states.flight_system` is linear in per-state scalars times
fixed spatial fields: with ``u`` the burning elements' indicator over the burn
length, ``b`` the propellant burned and ``I`` the ``I2/A`` of each element,

* ``rhoA = rhoA0 - b u`` and ``rhoI = (rhoA0 - b u) I`` (``M_T, M_R``, and with
  ``c^2``, ``c`` or ``cdot`` the velocity terms ``K_A, K_I, C_1, C_2, K_a1, K_a2``);
* ``EI = s EI0`` (``K_E``; ``C_s`` with ``2 zeta sqrt(s) / omega_1``);
* ``P(x) = f_s + p_x x + a (m0(x) - b mu(x)) - p_c A_c [x > l_1]`` (``K_w``; ``m0``,
  ``mu`` the mass ahead of ``x`` for ``rhoA0`` and ``u``);
* ``q`` and ``q / c`` times the normal force slope (``K_AR, C_AR``), ``-mdot`` times
  ``u`` (``C_rho``), the follower forces (``K_nc1``, ``K_nc2``).

So in a basis ``Phi`` shared by every state (and its complement ``Psi`` for the
truncation correction) each part is projected once, and a state's reduced matrices
are the weighted sum of the parts' projections: a few hundred operations per state
instead of assembling and projecting the element matrices. The parts are built by
the ordinary assembler (:func:`fem.assembly.element_system`, one term at a time),
and the tests check that the sum equals the projection of :func:`flight_system`.
"""

from dataclasses import dataclass

import numpy as np
import torch

from fem.assembly import DTYPE, Loads, Matrices, Properties, element_system
from fem.eigen import ReducedBasis
from fem.flight.aerodynamics import normal_force_slope
from fem.flight.states import follower_split, mass_ahead
from fem.flight.trajectory import State
from fem.flight.vehicle import Vehicle
from fem.terms import ALL_TERMS


@dataclass(frozen=True)
class Part:
    """One fixed part: the matrix it enters (``M``, ``C`` or ``K``), its name, and the
    key of its per-state weight (see :meth:`ReducedFlight.weights`).
    """

    matrix: str
    name: str
    weight: str


class ReducedFlight:
    """The reduced matrices of a vehicle's flight states in ``basis``.

    ``R``: `n_parts x k x k` projections ``Phi^T X Phi``; ``B``, ``Bt``:
    `n_parts x (ndof - k) x k` couplings ``Psi^T X Phi`` and ``Psi^T X^T Phi``; ``d``:
    `n_parts x (ndof - k)` diagonals of ``Psi^T X Psi``.
    """

    def __init__(self, vehicle: Vehicle, basis: ReducedBasis, terms=ALL_TERMS):
        self.vehicle, self.basis = vehicle, basis
        model = vehicle.model
        self.terms = frozenset(model.terms(terms))
        self.negated = model.negated
        parts, systems = self._parts()
        # parts entering one matrix with one weight are summed: fewer terms per state
        groups: dict[tuple[str, str], tuple[list[str], torch.Tensor]] = {}
        for part, system in zip(parts, systems, strict=True):
            X = getattr(system.matrices(), part.matrix)[0]
            names, total = groups.get((part.matrix, part.weight), ([], 0))
            groups[part.matrix, part.weight] = ([*names, part.name], total + X)
        self.parts = [Part(matrix, " + ".join(names), weight)
                      for (matrix, weight), (names, _) in groups.items()]
        X = torch.stack([total for _, total in groups.values()])
        Phi, Psi = basis.Phi, basis.complement
        self.R = Phi.T @ X @ Phi
        self.B = Psi.T @ X @ Phi
        self.Bt = Psi.T @ X.transpose(1, 2) @ Phi
        self.d = torch.einsum("ij,tij->tj", Psi, X @ Psi)
        self.index = {m: [i for i, p in enumerate(self.parts) if p.matrix == m] for m in "MCK"}

    # -- parts --------------------------------------------------------------------------
    def _parts(self) -> tuple[list[Part], list]:
        v, mesh = self.vehicle, self.vehicle.mesh
        n = mesh.n_elem
        u = v.burning / v.burn_length  # per element, 1/m
        inertia = v.I2_over_A
        rhoA0 = v.rhoA0
        x = mesh.x_quad
        zeros = np.zeros(n)
        fields = {
            "rhoA0": (rhoA0, rhoA0 * inertia), "u": (u, u * inertia),
        }
        on, parts, systems = self.terms, [], []

        def add(name: str, term: str, weight: str, *, matrix: str | None = None,
                props: dict | None = None, loads: dict | None = None, **kwargs) -> None:
            if term not in on:
                return
            t = lambda a: torch.as_tensor(np.asarray(a, dtype=float), dtype=DTYPE)[None]  # noqa: E731
            p = {"EI": zeros, "rhoA": zeros, "rhoI": zeros, "rhoA_dot": zeros,
                 "rhoI_dot": zeros, **(props or {})}
            system = element_system(mesh, Properties(*(t(p[k]) for k in (
                "EI", "rhoA", "rhoI", "rhoA_dot", "rhoI_dot"))), Loads(**(loads or {})),
                terms={term}, negated=self.negated & {term}, **kwargs)
            parts.append(Part(matrix or _matrix_of(term), name, weight))
            systems.append(system)

        for key, sign in (("rhoA0", "one"), ("u", "minus_b")):
            rhoA, rhoI = fields[key]
            add(f"M_T[{key}]", "M_T", sign, props={"rhoA": rhoA})
            add(f"M_R[{key}]", "M_R", sign, props={"rhoI": rhoI})
            add(f"K_A[{key}]", "K_A", sign + "*c2", props={"rhoA": rhoA},
                loads={"speed": 1.0})
            add(f"K_I[{key}]", "K_I", sign + "*c2", props={"rhoI": rhoI},
                loads={"speed": 1.0})
            add(f"C_1[{key}]", "C_1", sign + "*c", props={"rhoA": rhoA}, loads={"speed": 1.0})
            add(f"C_2[{key}]", "C_2", sign + "*c", props={"rhoI": rhoI}, loads={"speed": 1.0})
            add(f"K_a1[{key}]", "K_a1", sign + "*cdot", props={"rhoA": rhoA},
                loads={"acceleration": 1.0})
            add(f"K_a2[{key}]", "K_a2", sign + "*cdot", props={"rhoI": rhoI},
                loads={"acceleration": 1.0})
        EI0 = mesh.element_values("EI")
        add("K_E", "K_E", "s", props={"EI": EI0})
        if v.zeta != 0:
            add("C_s", "C_s", "damping", matrix="C", props={"EI": EI0}, zeta=0.5, omega1=1.0)
        m0 = mass_ahead(mesh, rhoA0, x)
        mu = mass_ahead(mesh, u, x)
        motor = (x > v.motor_front).astype(float)
        for name, field, weight in (("1", np.ones_like(x), "f_s"), ("x", x, "p_x"),
                                    ("m0", m0, "a"), ("mu", mu, "minus_a_b"),
                                    ("motor", motor, "minus_closure")):
            add(f"K_w[{name}]", "K_w", weight, loads={"axial_force": torch.as_tensor(field)})
        dCN = torch.as_tensor(normal_force_slope(x, v.element_centres, v.element_radii))
        add("K_AR", "K_AR", "q_nfs", loads={"normal_force_slope": dCN, "dynamic_pressure": 1.0})
        add("C_AR", "C_AR", "q_over_c_nfs", loads={"normal_force_slope": dCN,
                                                   "dynamic_pressure": 1.0, "speed": 1.0})
        add("C_rho", "C_rho", "minus_mdot", props={"rhoA_dot": u, "rhoI_dot": u * inertia})
        add("K_nc1[tail]", "K_nc1", "tail", loads={"thrust": 1.0})
        if v.model.consistent_thrust:
            add("K_nc1[l_1]", "K_nc1", "closure", loads={"interior_follower": 1.0,
                                                        "interior_node": v.motor_front_node})
        add("K_nc2", "K_nc2", "f_s", loads={"nose_force": 1.0})
        return parts, systems

    # -- weights ------------------------------------------------------------------------
    def weights(self, state: State, stiffness_scale: np.ndarray,
                normal_force_scale: np.ndarray) -> torch.Tensor:
        """Per-state weights of the parts: `n_states x n_parts` (states flattened
        sample-major from ``state``'s `n_samples x n_mach`; the two scales `n_samples`).
        """
        m = state.mach.shape[1]
        flat = lambda a: np.asarray(a, dtype=float).reshape(-1)  # noqa: E731
        c, b = flat(state.speed), flat(state.burned)
        s = np.repeat(stiffness_scale, m)
        nfs = np.repeat(normal_force_scale, m)
        a = flat(state.sensed_acceleration)
        q = flat(state.dynamic_pressure)
        tail, closure = (flat(f) for f in follower_split(self.vehicle, state))
        cdot = flat(state.acceleration)
        safe = np.where(c > 0, c, 1.0)
        values = {
            "one": np.ones_like(c), "minus_b": -b, "s": s,
            "damping": 2 * self.vehicle.zeta * np.sqrt(s) / self.vehicle.omega1,
            "f_s": flat(state.nose_drag), "p_x": flat(state.friction_per_length), "a": a,
            "minus_a_b": -a * b,
            "minus_closure": -flat(state.chamber_pressure) * self.vehicle.port_area,
            "q_nfs": q * nfs, "q_over_c_nfs": np.where(c > 0, q / safe, 0.0) * nfs,
            "minus_mdot": -flat(state.mass_flow), "tail": tail, "closure": closure,
        }
        for factor, x in (("c2", c * c), ("c", c), ("cdot", cdot)):
            values[f"one*{factor}"] = x
            values[f"minus_b*{factor}"] = -b * x
        return torch.as_tensor(np.stack([values[p.weight] for p in self.parts], axis=1),
                               dtype=DTYPE)

    # -- sums ---------------------------------------------------------------------------
    def _sum(self, w: torch.Tensor, parts: torch.Tensor, matrix: str) -> torch.Tensor:
        """``sum_t w[:, t] parts[t]`` over the parts of ``matrix``: one real matrix product
        (its rows do not depend on the batch they come in; the tests check it).
        """
        index = self.index[matrix]
        if not index:
            return torch.zeros(w.shape[0], *parts.shape[1:], dtype=parts.dtype)
        flat = parts[index].reshape(len(index), -1)
        return (w[:, index] @ flat).reshape(w.shape[0], *parts.shape[1:])

    def matrices(self, w: torch.Tensor) -> Matrices:
        """Reduced ``M, C, K`` of the states with weights ``w``: each `batch x k x k`."""
        return Matrices(*(self._sum(w, self.R, m) for m in "MCK"))

    def coupling(self, w: torch.Tensor) -> "AffineCoupling":
        return AffineCoupling(self, w)


@dataclass(frozen=True)
class AffineCoupling:
    """:class:`fem.eigen.Coupling` of states given by their part weights."""

    flight: ReducedFlight
    w: torch.Tensor

    def residual(self, rows: torch.Tensor, y: torch.Tensor, z: torch.Tensor, *,
                 transpose: bool = False) -> torch.Tensor:
        """``(z^2 B_M + z B_C + B_K) y`` with ``B_X = sum_t w_t B_t`` summed once per state
        (several eigenvalues of one state share it), in real arithmetic.
        """
        f = self.flight
        unique, inverse = torch.unique(rows, return_inverse=True)
        B = f.Bt if transpose else f.B  # n_parts x (ndof - k) x k
        out = torch.zeros(y.shape[0], B.shape[1], dtype=y.dtype)
        power = {"M": z * z, "C": z, "K": torch.ones_like(z)}
        for matrix in "MCK":
            B_x = f._sum(self.w[unique], B, matrix)[inverse]  # n x (ndof - k) x k
            applied = torch.complex(B_x @ y.real[..., None], B_x @ y.imag[..., None])[..., 0]
            out += power[matrix][:, None] * applied
        return out

    def diagonal(self, rows: torch.Tensor) -> Matrices:
        return Matrices(*(self.flight._sum(self.w[rows], self.flight.d, m) for m in "MCK"))


def _matrix_of(term: str) -> str:
    from fem.terms import TERMS

    return TERMS[term].matrix if term in TERMS else "K"
