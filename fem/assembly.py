"""Batched PyTorch assembly of ``M, C, K`` for many beams and flight states at once.

Axis order throughout: batch x elements x quadrature points x local dofs. Every
element of every batch member is integrated in one ``einsum`` per derivative pair
and scattered into the global matrices with one ``index_add_``; there is no Python
loop over elements or batch members. Output matrices are `batch x ndof x ndof`
float64, boundary conditions applied (constrained dofs removed).
"""

from collections.abc import Iterable
from dataclasses import dataclass, field
from functools import cache

import numpy as np
import torch

from fem.elements import reference_basis, slope_dofs
from fem.errors import InputError
from fem.mesh import Mesh
from fem.modes import first_elastic_frequency
from fem.quadrature import gauss_legendre
from fem.terms import ALL_TERMS, TERMS, Fields, check_terms

DTYPE = torch.float64


def _as_batch(value: object, shape: tuple[int, ...], name: str) -> torch.Tensor:
    """``value`` as a float64 tensor of ``shape``, broadcasting (scalars, shared rows)."""
    tensor = torch.as_tensor(value, dtype=DTYPE)
    try:
        return torch.broadcast_to(tensor, shape)
    except RuntimeError:
        raise InputError(f"{name}: expected shape {shape} (or broadcastable to it), "
                         f"got {tuple(tensor.shape)}") from None


@dataclass(frozen=True)
class Properties:
    """Element properties: each `batch x n_elem` float64 (per element constant).

    ``rhoA_dot, rhoI_dot`` are the rates of change of mass and rotary inertia per unit
    length (negative where propellant burns); zero by default.
    """

    EI: torch.Tensor
    rhoA: torch.Tensor
    rhoI: torch.Tensor
    rhoA_dot: torch.Tensor | float = 0.0
    rhoI_dot: torch.Tensor | float = 0.0

    def checked(self, mesh: Mesh) -> "Properties":
        """Tensors with the shapes checked against ``mesh``: `batch x n_elem`."""
        EI = torch.as_tensor(self.EI, dtype=DTYPE)
        if EI.ndim != 2 or EI.shape[1] != mesh.n_elem:
            raise InputError(f"EI: expected `batch x n_elem` with n_elem = {mesh.n_elem}, "
                             f"got {tuple(EI.shape)}")
        shape = tuple(EI.shape)
        return Properties(EI, *(_as_batch(getattr(self, n), shape, n)
                                for n in ("rhoA", "rhoI", "rhoA_dot", "rhoI_dot")))

    @classmethod
    def of_mesh(cls, mesh: Mesh, batch: int = 1) -> "Properties":
        """The segments' own properties, repeated ``batch`` times."""
        def rows(name: str) -> torch.Tensor:
            return torch.as_tensor(mesh.element_values(name), dtype=DTYPE).expand(batch, -1)
        return cls(rows("EI"), rows("rhoA"), rows("rhoI"))


@dataclass(frozen=True)
class Loads:
    """Flight state of each batch member.

    Scalars per member (`batch`): ``speed`` c, ``acceleration`` cdot, ``dynamic_pressure``
    q, ``thrust`` f_t (follower, tail), ``nose_force`` f_s (follower, nose). Distributions
    at the mesh's quadrature points :attr:`Mesh.x_quad` (`batch x n_elem x n_quad`):
    ``axial_force`` P (compressive positive) and ``normal_force_slope`` dCN/dalpha / q.
    Any of them may be a plain number, broadcast to its shape.
    """

    speed: torch.Tensor | float = 0.0
    acceleration: torch.Tensor | float = 0.0
    dynamic_pressure: torch.Tensor | float = 0.0
    thrust: torch.Tensor | float = 0.0
    nose_force: torch.Tensor | float = 0.0
    axial_force: torch.Tensor | float = 0.0
    normal_force_slope: torch.Tensor | float = 0.0
    _scalars: tuple[str, ...] = field(default=("speed", "acceleration", "dynamic_pressure",
                                               "thrust", "nose_force"), repr=False)

    def checked(self, mesh: Mesh, batch: int) -> "Loads":
        scalars = {n: _as_batch(getattr(self, n), (batch,), n) for n in self._scalars}
        shape = (batch, mesh.n_elem, mesh.n_quad)
        fields = {n: _as_batch(getattr(self, n), shape, n)
                  for n in ("axial_force", "normal_force_slope")}
        return Loads(**scalars, **fields)


@dataclass(frozen=True)
class Matrices:
    """Assembled system ``M d'' + C d' + K d = 0``: each `batch x ndof x ndof` float64."""

    M: torch.Tensor
    C: torch.Tensor
    K: torch.Tensor


@cache
def _weighted_products(p: int, n_quad: int, a: int, b: int) -> torch.Tensor:
    """``w_q H_a[q, i] H_b[q, j]`` on the reference element: `n_quad x n_local x n_local`."""
    xi, w = gauss_legendre(n_quad)
    Ha, Hb = reference_basis(p, xi, a), reference_basis(p, xi, b)
    return torch.as_tensor(np.einsum("q,qi,qj->qij", w, Ha, Hb), dtype=DTYPE)


def _fields(props: Properties, loads: Loads) -> Fields:
    def element(t: torch.Tensor) -> torch.Tensor:
        return t[:, :, None]

    def member(t: torch.Tensor) -> torch.Tensor:
        return t[:, None, None]

    return Fields(
        EI=element(props.EI), rhoA=element(props.rhoA), rhoI=element(props.rhoI),
        rhoA_dot=element(props.rhoA_dot), rhoI_dot=element(props.rhoI_dot),
        c=member(loads.speed), cdot=member(loads.acceleration), q=member(loads.dynamic_pressure),
        P=loads.axial_force, dCN=loads.normal_force_slope,
    )


def _integrate(mesh: Mesh, a: int, b: int, coefficient: torch.Tensor) -> torch.Tensor:
    """``∫ coefficient N^(a)T N^(b) dx`` per element: `batch x n_elem x n_local x n_local`."""
    lengths = torch.as_tensor(mesh.lengths, dtype=DTYPE)
    scale = torch.where(torch.as_tensor(slope_dofs(mesh.p)), lengths[:, None],
                        torch.ones(mesh.n_elem, mesh.n_local, dtype=DTYPE))
    W = _weighted_products(mesh.p, mesh.n_quad, a, b)
    coefficient = coefficient.expand(-1, mesh.n_elem, mesh.n_quad)
    E = torch.einsum("beq,qij->beij", coefficient, W)
    jacobian = lengths ** (1 - a - b)
    return E * (jacobian[:, None, None] * scale[:, :, None] * scale[:, None, :])[None]


def _scatter(mesh: Mesh, element_matrices: torch.Tensor) -> torch.Tensor:
    """Sum element matrices into the global matrix, constrained dofs left out."""
    batch = element_matrices.shape[0]
    keep, index = (torch.as_tensor(a) for a in mesh.scatter_index)
    out = torch.zeros(batch, mesh.ndof * mesh.ndof, dtype=DTYPE)
    out.index_add_(1, index, element_matrices.reshape(batch, -1)[:, keep])
    return out.reshape(batch, mesh.ndof, mesh.ndof)


def element_matrices(mesh: Mesh, props: Properties, loads: Loads, names: Iterable[str],
                     damping: torch.Tensor | None = None) -> dict[str, torch.Tensor]:
    """Signed element matrices of the given distributed terms, summed per target matrix.

    Returns ``{"M": ..., "C": ..., "K": ...}`` with the targets that occur, each
    `batch x n_elem x n_local x n_local`. The sign is the one with which the term
    enters its matrix (``K_I``, ``K_A``, ``K_w`` negative). ``damping`` (`batch`), when
    given, adds structural damping ``C_s = damping * K_E`` to ``C``.
    """
    f = _fields(props, loads)
    groups: dict[tuple[str, int, int, bool], torch.Tensor] = {}

    def add(key: tuple[str, int, int, bool], value: torch.Tensor) -> None:
        groups[key] = groups[key] + value if key in groups else value

    for name in names:
        term = TERMS[name]
        for integral in term.integrals:
            add((term.matrix, integral.a, integral.b, integral.skew),
                term.sign * integral.coefficient(f))
    if damping is not None:
        add(("C", 2, 2, False), damping[:, None, None] * f.EI)
    out: dict[str, torch.Tensor] = {}
    for (matrix, a, b, skew), coefficient in groups.items():
        E = _integrate(mesh, a, b, coefficient)
        if skew:
            E = E - E.transpose(-1, -2)
        out[matrix] = out[matrix] + E if matrix in out else E
    return out


def stationary_frequency(mesh: Mesh, props: Properties, terms: Iterable[str] = ALL_TERMS
                         ) -> torch.Tensor:
    """First elastic frequency (rad/s, `batch`) of the undamped beam at rest.

    Uses the mass terms switched on and ``K_E``; members with the same properties
    (flight states of one beam) share one eigen-solution.
    """
    props = props.checked(mesh)
    batch = props.EI.shape[0]
    rows = torch.cat([props.EI, props.rhoA, props.rhoI], dim=1)
    shared = bool((rows == rows[:1]).all())
    if shared:
        props = Properties(props.EI[:1], props.rhoA[:1], props.rhoI[:1]).checked(mesh)
    masses = [n for n in ("M_T", "M_R") if n in set(terms)]
    blocks = element_matrices(mesh, props, Loads().checked(mesh, props.EI.shape[0]),
                              [*masses, "K_E"])
    omega1 = first_elastic_frequency(_scatter(mesh, blocks["M"]), _scatter(mesh, blocks["K"]),
                                     mesh.n_rigid)
    return omega1.expand(batch) if shared else omega1


def _project(mesh: Mesh, element_matrices: torch.Tensor, basis: torch.Tensor) -> torch.Tensor:
    """``sum_e Phi_e^T E_e Phi_e`` without forming the global matrix: `batch x k x k`.

    ``basis``: `ndof x k` or `batch x ndof x k`, rows in the reduced dof order.
    """
    full = torch.zeros(*basis.shape[:-2], mesh.n_dof_full, basis.shape[-1], dtype=DTYPE)
    full[..., torch.as_tensor(mesh.free), :] = basis
    local = full[..., torch.as_tensor(mesh.element_dofs), :]  # [batch x] n_elem x n_local x k
    pattern = "beik,beij,bejl->bkl" if basis.ndim == 3 else "eik,beij,ejl->bkl"
    return torch.einsum(pattern, local, element_matrices, local)


def assemble(mesh: Mesh, props: Properties, loads: Loads | None = None, *,
             terms: Iterable[str] = ALL_TERMS, zeta: torch.Tensor | float = 0.0,
             omega1: torch.Tensor | float | None = None,
             basis: torch.Tensor | None = None) -> Matrices:
    """Assemble ``M, C, K`` (`batch x ndof x ndof` float64) for every batch member.

    Parameters
    ----------
    mesh : the beam's elements and boundary conditions.
    props : element properties, `batch x n_elem`.
    loads : flight state (`batch` scalars, `batch x n_elem x n_quad` distributions);
        ``None`` for a beam at rest.
    terms : names of the switched-on terms (:data:`fem.terms.ALL_TERMS`).
    zeta : structural damping ratio (`batch` or scalar) of ``C_s = (2 zeta/omega_1) K_E``.
    omega1 : first elastic frequency (rad/s, `batch` or scalar) for ``C_s``; by default
        that of the undamped beam at rest (:func:`stationary_frequency`).
    basis : optional modal basis ``Phi`` (`ndof x k` or `batch x ndof x k`); then the
        matrices ``Phi^T X Phi`` (`batch x k x k`) are assembled element by element,
        never forming the `ndof x ndof` ones.
    """
    props = props.checked(mesh)
    batch = props.EI.shape[0]
    loads = (loads or Loads()).checked(mesh, batch)
    on = check_terms(terms)
    zeta_t = _as_batch(zeta, (batch,), "zeta")
    damping = None
    if "C_s" in on and bool(torch.any(zeta_t != 0)):
        if omega1 is None:
            omega1 = stationary_frequency(mesh, props, on)
        damping = 2 * zeta_t / _as_batch(omega1, (batch,), "omega1")
    blocks = element_matrices(mesh, props, loads, [n for n in TERMS if n in on], damping)
    if basis is None:
        size = mesh.ndof
        M, C, K = (_scatter(mesh, blocks[m]) if m in blocks
                   else torch.zeros(batch, size, size, dtype=DTYPE) for m in "MCK")
    else:
        basis = torch.as_tensor(basis, dtype=DTYPE)
        size = basis.shape[-1]
        M, C, K = (_project(mesh, blocks[m], basis) if m in blocks
                   else torch.zeros(batch, size, size, dtype=DTYPE) for m in "MCK")

    def add_point(row: int | None, col: int | None, value: torch.Tensor) -> None:
        if row is None or col is None:
            return  # the end is constrained: the force does no work
        if basis is None:
            K[:, row, col] += value
        else:
            outer = basis[..., row, :, None] * basis[..., col, None, :]
            K.add_(value[:, None, None] * outer)

    if "K_nc1" in on:
        add_point(mesh.end_dof("tail", "w"), mesh.end_dof("tail", "slope"), loads.thrust)
    if "K_nc2" in on:
        add_point(mesh.end_dof("nose", "w"), mesh.end_dof("nose", "slope"), -loads.nose_force)
    return Matrices(M, C, K)
