"""The named matrix terms of the model (spec section 3), each switchable by name.

Every distributed term is a sum of integrals ``∫ coefficient(x) N^(a)T N^(b) dx`` over
each element, where ``N^(a)`` is the ``a``-th x-derivative of the shape-function row;
a *skew* integral enters as ``E - E^T``. ``sign`` says how the term enters its matrix
(``K_I``, ``K_A`` and ``K_w`` are subtracted from ``K``). Coefficients are evaluated on
a :class:`Fields` whose tensors broadcast to `batch x n_elem x n_quad`.

Two terms are not integrals: the follower forces ``K_nc1`` (thrust, tail) and
``K_nc2`` (drag, nose) are point entries (added to the end elements' ``K`` blocks by
:func:`fem.assembly.element_system`), and ``C_s`` is structural damping built from
``K_E`` (spec section 6).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

if TYPE_CHECKING:  # the term table itself is plain data: importing it needs no PyTorch
    import torch

Matrix = Literal["M", "C", "K"]


@dataclass(frozen=True)
class Fields:
    """Coefficient fields, each broadcastable to `batch x n_elem x n_quad` float64.

    Element properties ``EI, rhoA, rhoI, rhoA_dot, rhoI_dot``; flight state ``c``
    (speed along the axis, ``c_x``), ``cdot`` (its rate), ``q`` (dynamic pressure),
    ``cz`` (speed across the axis at a trim angle of attack); distributions ``P``
    (axial force, compressive positive) and ``dCN`` (normal force per unit length per
    radian, divided by ``q``).
    """

    EI: torch.Tensor
    rhoA: torch.Tensor
    rhoI: torch.Tensor
    rhoA_dot: torch.Tensor
    rhoI_dot: torch.Tensor
    c: torch.Tensor
    cdot: torch.Tensor
    q: torch.Tensor
    P: torch.Tensor
    dCN: torch.Tensor
    cz: torch.Tensor | float = 0.0


@dataclass(frozen=True)
class Integral:
    """One weighted product ``∫ coefficient N^(a)T N^(b) dx`` of derivatives ``a``, ``b``."""

    a: int
    b: int
    coefficient: Callable[[Fields], torch.Tensor]
    skew: bool = False


@dataclass(frozen=True)
class Term:
    """A named term of the equation of motion: its matrix, sign, integrals and meaning."""

    name: str
    matrix: Matrix
    sign: int
    integrals: tuple[Integral, ...]
    doc: str


def _q_over_c(f: Fields) -> torch.Tensor:
    import torch

    c = torch.as_tensor(f.c)
    safe = torch.where(c > 0, c, torch.ones_like(c))
    return torch.where(c > 0, f.q / safe, torch.zeros_like(c)) * f.dCN


_TERMS = (
    Term("M_T", "M", +1, (Integral(0, 0, lambda f: f.rhoA),), "translational mass, rhoA N^T N"),
    Term("M_R", "M", +1, (Integral(1, 1, lambda f: f.rhoI),), "rotary inertia, rhoI N'^T N'"),
    Term("K_E", "K", +1, (Integral(2, 2, lambda f: f.EI),), "elastic stiffness, EI N''^T N''"),
    Term("K_I", "K", -1, (Integral(2, 2, lambda f: f.rhoI * f.c**2),),
         "velocity-induced curvature, rhoI c^2 N''^T N''"),
    Term("K_A", "K", -1, (Integral(1, 1, lambda f: f.rhoA * (f.c**2 + f.cz**2)),),
         "velocity-induced curvature, rhoA (c_x^2 + c_z^2) N'^T N'"),
    Term("K_w", "K", -1, (Integral(1, 1, lambda f: f.P),),
         "axial force (compressive positive), P(x) N'^T N'"),
    Term("K_a1", "K", +1, (Integral(0, 1, lambda f: f.rhoA * f.cdot),),
         "axial acceleration, rhoA cdot N^T N'"),
    Term("K_a2", "K", +1, (Integral(1, 2, lambda f: f.rhoI * f.cdot),),
         "axial acceleration, rhoI cdot N'^T N''"),
    Term("C_1", "C", +1, (Integral(0, 1, lambda f: f.rhoA * f.c, skew=True),),
         "gyroscopic, rhoA c (N^T N' - N'^T N)"),
    Term("C_2", "C", +1, (Integral(1, 2, lambda f: f.rhoI * f.c, skew=True),),
         "gyroscopic, rhoI c (N'^T N'' - N''^T N')"),
    Term("K_AR", "K", +1, (Integral(0, 1, lambda f: f.q * f.dCN),),
         "aerodynamic stiffness, q dCN/dalpha N^T N'"),
    Term("C_AR", "C", +1, (Integral(0, 0, _q_over_c),),
         "aerodynamic damping, q dCN/dalpha / c N^T N"),
    Term("C_rho", "C", +1, (Integral(0, 0, lambda f: f.rhoA_dot),
                            Integral(1, 1, lambda f: f.rhoI_dot)),
         "variable mass, rhoA_dot N^T N + rhoI_dot N'^T N'"),
)

TERMS: dict[str, Term] = {t.name: t for t in _TERMS}
POINT_TERMS = {
    "K_nc1": "follower thrust at the tail: +f_t at row w(l), column w_x(l) of K",
    "K_nc2": "follower drag at the nose: -f_s at row w(0), column w_x(0) of K",
}
DAMPING_TERMS = {"C_s": "structural damping (2 zeta / omega_1) K_E"}
ALL_TERMS: tuple[str, ...] = (*TERMS, *POINT_TERMS, *DAMPING_TERMS)


def check_terms(names: object) -> frozenset[str]:
    """The set of switched-on term names; an unknown name is an input error."""
    from lvstab.errors import field_error

    chosen = frozenset(names)  # type: ignore[arg-type]
    unknown = sorted(chosen - set(ALL_TERMS))
    if unknown:
        raise field_error("terms", "names among " + ", ".join(ALL_TERMS), unknown[0])
    return chosen
