"""Batched PyTorch assembly of ``M, C, K`` for many beams and flight states at once.

Axis order throughout: batch x elements x quadrature points x local dofs. Every
element of every batch member is integrated in one ``einsum`` per derivative pair
and scattered into the global matrices with one ``index_add_``; there is no Python
loop over elements or batch members. Output matrices are `batch x ndof x ndof`
float64, boundary conditions applied (constrained dofs removed).
"""

from collections.abc import Iterable
from dataclasses import dataclass
from functools import cache
from typing import ClassVar

import numpy as np
import torch

from fem.element_system import ElementSystem
from fem.elements import reference_basis, slope_dofs
from fem.matrices import DTYPE, Matrices
from fem.mesh import Mesh
from fem.modes import first_elastic_frequency
from fem.quadrature import element_rule
from fem.terms import ALL_TERMS, TERMS, Fields, check_terms
from lvstab.errors import InputError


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
    q, ``thrust`` f_t (follower, tail), ``nose_force`` f_s (follower, nose) and
    ``interior_follower`` (a follower pushing toward the nose at node ``interior_node``,
    part of ``K_nc1``: the vehicle's forward-closure pressure under the consistent
    thrust split) and ``cross_speed`` ``c_z``, the speed across the axis at a trim
    angle of attack (``K_A`` takes ``c^2 + c_z^2``: eq 27's ``rhoA c_z^2 w_xx``; the
    other velocity terms take ``speed = c_x``). Distributions at the mesh's quadrature
    points :attr:`Mesh.x_quad` (`batch x n_elem x n_quad`): ``axial_force`` P
    (compressive positive) and ``normal_force_slope`` dCN/dalpha / q. Any of them may
    be a plain number, broadcast to its shape.
    """

    speed: torch.Tensor | float = 0.0
    acceleration: torch.Tensor | float = 0.0
    dynamic_pressure: torch.Tensor | float = 0.0
    thrust: torch.Tensor | float = 0.0
    nose_force: torch.Tensor | float = 0.0
    axial_force: torch.Tensor | float = 0.0
    normal_force_slope: torch.Tensor | float = 0.0
    interior_follower: torch.Tensor | float = 0.0
    interior_node: int | None = None
    cross_speed: torch.Tensor | float = 0.0
    SCALARS: ClassVar[tuple[str, ...]] = ("speed", "acceleration", "dynamic_pressure", "thrust",
                                          "nose_force", "interior_follower")

    def checked(self, mesh: Mesh, batch: int) -> "Loads":
        """The loads broadcast to ``batch`` members on ``mesh``'s quadrature points.

        Raises :class:`InputError` naming a field of the wrong shape.
        """
        scalars = {n: _as_batch(getattr(self, n), (batch,), n) for n in self.SCALARS}
        shape = (batch, mesh.n_elem, mesh.n_quad)
        fields = {n: _as_batch(getattr(self, n), shape, n)
                  for n in ("axial_force", "normal_force_slope")}
        node = self.interior_node
        if node is not None and not (isinstance(node, int) and 0 <= node <= mesh.n_elem):
            raise InputError(f"interior_node: expected a node index in 0..{mesh.n_elem}, "
                             f"got {node!r}")
        cross = _as_batch(self.cross_speed, (batch,), "cross_speed")
        return Loads(**scalars, **fields, interior_node=node, cross_speed=cross)


@cache
def _weighted_products(p: int, split: bool, a: int, b: int) -> torch.Tensor:
    """``w_q H_a[q, i] H_b[q, j]`` on the reference element: `n_quad x n_local x n_local`."""
    xi, w = element_rule(p, split)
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
        P=loads.axial_force, dCN=loads.normal_force_slope, cz=member(loads.cross_speed),
    )


def _integrate(mesh: Mesh, groups: list[tuple[int, int, bool, torch.Tensor]]) -> torch.Tensor:
    """Element matrices of several weighted shape-function products, in one contraction.

    ``sum over groups of ∫ coefficient N^(a)T N^(b) dx`` (``skew``: minus the
    transpose) per element: `batch x n_elem x n_local x n_local`.

    ``groups``: ``(a, b, skew, coefficient)``, coefficients broadcastable to
    `batch x n_elem x n_quad`. The element-length factors of each derivative pair go
    into its coefficient, the slope-dof scaling onto the sum.
    """
    lengths = torch.as_tensor(mesh.lengths, dtype=DTYPE)
    coefficients, products = [], []
    for a, b, skew, coefficient in groups:
        W = _weighted_products(mesh.p, mesh.split_quadrature, a, b)
        products.append(W - W.transpose(-1, -2) if skew else W)
        coefficients.append((coefficient * (lengths ** (1 - a - b))[:, None])
                            .expand(-1, mesh.n_elem, mesh.n_quad))
    batch = max(c.shape[0] for c in coefficients)
    C = torch.cat([c.expand(batch, -1, -1) for c in coefficients], dim=2)
    W = torch.cat(products).reshape(-1, mesh.n_local**2)
    E = (C.reshape(-1, W.shape[0]) @ W).reshape(batch, mesh.n_elem, mesh.n_local, mesh.n_local)
    scale = torch.where(torch.as_tensor(slope_dofs(mesh.p)), lengths[:, None],
                        torch.ones(mesh.n_elem, mesh.n_local, dtype=DTYPE))
    return E * (scale[:, :, None] * scale[:, None, :])


def _point_blocks(mesh: Mesh, loads: Loads, names: Iterable[str], negated: frozenset,
                  batch: int) -> dict[str, torch.Tensor]:
    """The mesh's point masses in the terms ``names``, as element matrices.

    A point mass is a delta in ``rhoA`` (its inertia one in ``rhoI``) at its node:
    each integral ``∫ coefficient N^(a)T N^(b)`` with ``a, b <= 1`` takes the
    coefficient at the mass times the node's ``w`` (``a = 0``) or ``w_x`` (``a = 1``)
    reader: ``M_T`` (m), ``M_R`` (J), and the velocity terms of the mass (``K_A``: m c^2,
    ``C_1``, ``K_a1``); the curvature terms (``K_I``, ``K_a2``, ``C_2``, ``K_E``) take
    nothing (a rigid body has no curvature), nor the distributed loads (``K_w``,
    ``K_AR``, ``C_AR``, ``C_rho``: zero at a point). Node ``k`` lands in element ``k``'s
    local dofs 0, 1 (the tail node in the last element's 2, 3). Returns ``{"M", "C",
    "K"}`` (those that occur), each `batch x n_elem x n_local x n_local`.
    """
    nodes, mass, inertia = mesh.point_nodes
    zero = torch.zeros(1, 1, dtype=DTYPE)
    at = lambda t: torch.as_tensor(t, dtype=DTYPE)[:, None]  # noqa: E731  batch x 1
    f = Fields(EI=zero, rhoA=torch.as_tensor(mass, dtype=DTYPE)[None],
               rhoI=torch.as_tensor(inertia, dtype=DTYPE)[None], rhoA_dot=zero, rhoI_dot=zero,
               c=at(loads.speed), cdot=at(loads.acceleration), q=at(loads.dynamic_pressure),
               P=zero, dCN=zero, cz=at(loads.cross_speed))
    element = torch.as_tensor(np.minimum(nodes, mesh.n_elem - 1))
    first = torch.as_tensor(np.where(nodes < mesh.n_elem, 0, 2))  # the node's w dof
    out: dict[str, torch.Tensor] = {}
    for name in names:
        term = TERMS[name]
        sign = -term.sign if name in negated else term.sign
        for integral in term.integrals:
            if integral.a > 1 or integral.b > 1:
                continue
            value = torch.broadcast_to(sign * integral.coefficient(f), (batch, nodes.size))
            if term.matrix not in out:
                out[term.matrix] = torch.zeros(batch, mesh.n_elem, mesh.n_local, mesh.n_local,
                                               dtype=DTYPE)
            block = out[term.matrix]
            block[:, element, first + integral.a, first + integral.b] += value
            if integral.skew:
                block[:, element, first + integral.b, first + integral.a] -= value
    return out


def element_matrices(mesh: Mesh, props: Properties, loads: Loads, names: Iterable[str],
                     damping: torch.Tensor | None = None,
                     negated: Iterable[str] = (), *, points: bool = True
                     ) -> dict[str, torch.Tensor]:
    """Signed element matrices of the given distributed terms, summed per target matrix.

    Returns ``{"M": ..., "C": ..., "K": ...}`` with the targets that occur, each
    `batch x n_elem x n_local x n_local`. The sign is the one with which the term
    enters its matrix (``K_I``, ``K_A``, ``K_w`` negative), reversed for the terms in
    ``negated``. ``damping`` (`batch`), when given, adds structural damping
    ``C_s = damping * K_E`` to ``C``. The mesh's point masses enter with ``points``
    (:func:`_point_blocks`; the reduced route's parts other than the fixed mass's
    leave them out).
    """
    names, negated = list(names), frozenset(negated)
    f = _fields(props, loads)
    groups: dict[tuple[str, int, int, bool], torch.Tensor] = {}

    def add(key: tuple[str, int, int, bool], value: torch.Tensor) -> None:
        groups[key] = groups[key] + value if key in groups else value

    for name in names:
        term = TERMS[name]
        for integral in term.integrals:
            sign = -term.sign if name in negated else term.sign
            add((term.matrix, integral.a, integral.b, integral.skew),
                sign * integral.coefficient(f))
    if damping is not None:
        add(("C", 2, 2, False), damping[:, None, None] * f.EI)
    by_matrix: dict[str, list[tuple[int, int, bool, torch.Tensor]]] = {}
    for (matrix, a, b, skew), coefficient in groups.items():
        by_matrix.setdefault(matrix, []).append((a, b, skew, coefficient))
    blocks = {matrix: _integrate(mesh, parts) for matrix, parts in by_matrix.items()}
    if points and mesh.point_masses:
        batch = max(b.shape[0] for b in blocks.values()) if blocks else props.EI.shape[0]
        for matrix, block in _point_blocks(mesh, loads, names, negated, batch).items():
            blocks[matrix] = blocks[matrix] + block if matrix in blocks else block
    return blocks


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
    stationary = ElementSystem(mesh, props.EI.shape[0], blocks).matrices()
    omega1 = first_elastic_frequency(stationary.M, stationary.K, mesh.n_rigid)
    return omega1.expand(batch) if shared else omega1


def element_system(mesh: Mesh, props: Properties, loads: Loads | None = None, *,
                   terms: Iterable[str] = ALL_TERMS, zeta: torch.Tensor | float = 0.0,
                   omega1: torch.Tensor | float | None = None,
                   negated: Iterable[str] = (), points: bool = True) -> ElementSystem:
    """Element matrices of ``M, C, K`` (arguments as :func:`assemble`).

    ``points``: the mesh's point masses in them (:func:`element_matrices`).
    """
    props = props.checked(mesh)
    batch = props.EI.shape[0]
    loads = (loads or Loads()).checked(mesh, batch)
    on = check_terms(terms)
    negated = check_terms(negated)
    zeta_t = _as_batch(zeta, (batch,), "zeta")
    damping = None
    if "C_s" in on and bool(torch.any(zeta_t != 0)):
        if omega1 is None:
            omega1 = stationary_frequency(mesh, props, on)
        damping = 2 * zeta_t / _as_batch(omega1, (batch,), "omega1")
    blocks = element_matrices(mesh, props, loads, [n for n in TERMS if n in on], damping,
                              negated, points=points)
    # K_nc1, K_nc2: K[w, w_x] at the tail (last element, local 2, 3) and the nose
    # (first element, local 0, 1); an interior follower at node n sits in element n's
    # block (local 0, 1), or the last one's at the tail; a constrained dof drops out
    followers = [(-1, 2, 3, loads.thrust, "K_nc1"), (0, 0, 1, -loads.nose_force, "K_nc2")]
    if loads.interior_node is not None:
        node = loads.interior_node
        at = (node, 0, 1) if node < mesh.n_elem else (-1, 2, 3)
        followers.append((*at, loads.interior_follower, "K_nc1"))
    for element, row, col, value, name in followers:
        if name in negated:
            value = -value
        if name in on:
            K = blocks["K"].clone() if "K" in blocks else torch.zeros(
                batch, mesh.n_elem, mesh.n_local, mesh.n_local, dtype=DTYPE)
            K[:, element, row, col] += value
            blocks["K"] = K
    return ElementSystem(mesh, batch, blocks)


def assemble(mesh: Mesh, props: Properties, loads: Loads | None = None, *,
             terms: Iterable[str] = ALL_TERMS, zeta: torch.Tensor | float = 0.0,
             omega1: torch.Tensor | float | None = None,
             basis: torch.Tensor | None = None, negated: Iterable[str] = ()) -> Matrices:
    """Assemble ``M, C, K`` (`batch x ndof x ndof` float64) for every batch member.

    Parameters
    ----------
    mesh : the beam's elements and boundary conditions.
    props : element properties, `batch x n_elem`.
    loads : flight state (`batch` scalars, `batch x n_elem x n_quad` distributions);
        ``None`` for a beam at rest.
    terms : names of the switched-on terms (:data:`fem.terms.ALL_TERMS`).
    negated : names of terms that enter with the opposite sign (model forms).
    zeta : structural damping ratio (`batch` or scalar) of ``C_s = (2 zeta/omega_1) K_E``.
    omega1 : first elastic frequency (rad/s, `batch` or scalar) for ``C_s``; by default
        that of the undamped beam at rest (:func:`stationary_frequency`).
    basis : optional modal basis ``Phi`` (`ndof x k` or `batch x ndof x k`); then the
        matrices ``Phi^T X Phi`` (`batch x k x k`) are assembled element by element,
        never forming the `ndof x ndof` ones.
    """
    system = element_system(mesh, props, loads, terms=terms, zeta=zeta, omega1=omega1,
                            negated=negated)
    return system.matrices() if basis is None else system.project(basis)
