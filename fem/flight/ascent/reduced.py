"""Flight states in a shared modal basis, as weighted sums of fixed parts.

Every term of :func:`fem.flight.ascent.states.flight_system` is linear in per-state scalars times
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

**Samples with their own vehicles** (a :class:`fem.flight.ascent.variants.Fleet` whose
stiffness, mass, inertia or radii differ from sample to sample): each sample gets
its own basis, its own stationary modes at lift-off, and its own parts, assembled
for all samples at once (the assembler's batch) and projected in blocks of samples;
a state's sums then run over its sample's parts. So every sample is reduced exactly
as its own vehicle file would be, with the same accuracy.
"""

from dataclasses import dataclass

import numpy as np
import torch

from fem.assembly import Loads, Properties, assemble, element_system
from fem.eigen import ReducedBasis
from fem.flight.ascent.coefficients import POINT_FIELDS, TABLE, Fields, Table, spatial_fields
from fem.flight.ascent.trajectory import State
from fem.flight.ascent.variants import Fleet
from fem.flight.definition.tanks import frozen_liquid
from fem.flight.definition.vehicle import Vehicle
from fem.matrices import DTYPE, Matrices
from fem.modes import stationary_modes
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

    ``R``: `n_sets x n_parts x k x k` projections ``Phi^T X Phi``; ``couplings``:
    `n_sets x n_parts x (ndof - k) x 2k`, ``[B, Bt]`` side by side, the couplings
    ``B = Psi^T X Phi`` and ``Bt = Psi^T X^T Phi`` (each `... x k`); ``d``:
    `n_sets x n_parts x (ndof - k)` diagonals of ``Psi^T X Psi``. One set shared by
    every state, or with :meth:`of_fleet` one per sample (``ids``: the fleet's sample
    ids, in the order of the sets).
    """

    def __init__(self, vehicle: Vehicle, basis: ReducedBasis, terms=ALL_TERMS,
                 table: Table = TABLE):
        self._start(vehicle, terms, None, level=vehicle.alpha0 == 0, table=table)
        self.parts, X = self._grouped(self._fields_of(vehicle))
        self.R, B, Bt, self.d = (
            a[None] for a in _project(X[:, 0], basis.Phi, basis.complement))
        self.couplings = torch.cat([B, Bt], dim=-1)
        self.Phi = basis.Phi[None]  # n_sets x ndof x k: the state blocks' projection
        self._index()

    def _start(self, vehicle: Vehicle, terms, ids: np.ndarray | None, *, level: bool,
               table: Table) -> None:
        self.vehicle, self.table = vehicle, table
        self.terms = frozenset(vehicle.model.terms(terms))
        self.negated = vehicle.model.negated
        self.ids = ids
        self.level = level  # no trim angle anywhere: K_I and K_A share c^2

    def _index(self) -> None:
        """Each matrix's parts: a slice (:meth:`_grouped` keeps them side by side)."""
        self.index = {}
        for m in "MCK":
            mine = [i for i, p in enumerate(self.parts) if p.matrix == m]
            self.index[m] = slice(mine[0], mine[-1] + 1) if mine else slice(0, 0)

    @classmethod
    def of_fleet(cls, vehicle: Vehicle, fleet: Fleet, k: int, terms=ALL_TERMS,
                 block_bytes: float = 2**28, table: Table = TABLE) -> "ReducedFlight":
        """Each sample of ``fleet`` in its own basis of ``k`` stationary modes, with its
        own parts (assembled for blocks of samples of at most ``block_bytes`` of
        element matrices)."""
        self = cls.__new__(cls)
        self._start(vehicle, terms, np.asarray(fleet.ids),
                    level=vehicle.alpha0 == 0 and "alpha0" not in fleet.varied, table=table)
        mesh = vehicle.mesh
        per_sample = 8 * mesh.ndof**2 * 40  # about 40 parts before grouping
        size = max(1, int(block_bytes // per_sample))
        R, couplings, d, bases = [], [], [], []
        frozen = frozen_liquid(vehicle) if vehicle.tanks else None  # the nominal liquid
        for start in range(0, fleet.n, size):
            block = fleet.take(slice(start, start + size))
            fields = self._fields_of(vehicle, block)
            parts, E = self._grouped(fields, elements=True)
            Phi, Psi = _bases(mesh, fields, k, frozen)
            bases.append(Phi)
            R_b, B_b, Bt_b, d_b = _project_elements(mesh, E, Phi, Psi)
            R.append(R_b)
            couplings.append(torch.cat([B_b, Bt_b], dim=-1))
            d.append(d_b)
        self.parts = parts
        self.R, self.couplings, self.d = (torch.cat(a) for a in (R, couplings, d))
        self.Phi = torch.cat(bases)
        self._index()
        return self

    def sets(self, state: State) -> torch.Tensor | None:
        """Each state's set of parts (`n_states`, flattened as the weights), or ``None``
        for the one shared set."""
        if self.ids is None:
            return None
        m = state.mach.shape[1]
        where = np.searchsorted(self.ids, np.asarray(state.fleet.ids))
        return torch.as_tensor(np.repeat(where, m))

    # -- parts --------------------------------------------------------------------------
    def _fields_of(self, v: Vehicle, fleet: Fleet | None = None) -> Fields:
        """The spatial fields the parts are built of (:func:`spatial_fields`)."""
        return spatial_fields(v, fleet, self.table)

    def _grouped(self, fields: Fields, *, elements: bool = False
                 ) -> tuple[list[Part], torch.Tensor]:
        """The parts, those entering one matrix with one weight summed (fewer terms per
        state), and their matrices: assembled, `n_parts x g x ndof x ndof`, or with
        ``elements`` as element matrices, `n_parts x g x n_elem x n_local x n_local`
        (summed before assembly: each sample's parts in one scatter)."""
        parts, systems = self._parts(fields)
        groups: dict[tuple[str, str], tuple[list[str], torch.Tensor]] = {}
        for part, system in zip(parts, systems, strict=True):
            X = (system.blocks[part.matrix] if elements
                 else getattr(system.matrices(), part.matrix))
            names, total = groups.get((part.matrix, part.weight), ([], 0))
            groups[part.matrix, part.weight] = ([*names, part.name], total + X)
        g = max(total.shape[0] for _, total in groups.values())
        # those of one matrix side by side (M, C, K; each in the table's order): a sum
        # reads its parts as a slice, not a copy
        order = sorted(groups, key=lambda key: "MCK".index(key[0]))
        return ([Part(matrix, " + ".join(groups[matrix, weight][0]), weight)
                 for matrix, weight in order],
                torch.stack([groups[key][1].expand(g, *groups[key][1].shape[1:])
                             for key in order]))

    def _parts(self, fields: Fields) -> tuple[list[Part], list]:
        """One part per (term, pair) of the table (:meth:`Table.parts`), assembled by the
        ordinary assembler with the pair's field in the input it enters and 1 in the
        term's kinematic loads."""
        v, mesh = self.vehicle, self.vehicle.mesh
        n = mesh.n_elem
        f = fields.values
        g = max((np.shape(f[k])[0] for k in fields.per_sample), default=1)
        zeros = np.zeros(n)
        t = lambda a: torch.as_tensor(np.broadcast_to(np.asarray(a, dtype=float),  # noqa: E731
                                                      (g, n)).copy(), dtype=DTYPE)
        parts, systems = [], []
        for name, term, reads, pairs, weight in self.table.parts(
                self.terms, level=self.level, consistent=v.model.consistent_thrust,
                damped=v.zeta != 0 or self.ids is not None, present=frozenset(f)):
            props = {"EI": zeros, "rhoA": zeros, "rhoI": zeros, "rhoA_dot": zeros,
                     "rhoI_dot": zeros}
            loads: dict = {unit: 1.0 for unit in reads.unit}
            kwargs: dict = {}
            for slot, pair in zip(reads.inputs, pairs, strict=True):
                value = f[pair.field]
                if slot in PROPERTY_INPUTS:
                    props[PROPERTY_INPUTS[slot]] = value
                else:
                    loads[slot] = value if pair.field == "unit" else torch.as_tensor(value)
                if slot == "EI_damping":
                    kwargs = {"zeta": 0.5, "omega1": 1.0}  # 2 zeta / omega_1 = 1
                if slot == "interior_follower":
                    loads["interior_node"] = v.motor_front_node
            system = element_system(mesh, Properties(*(t(props[k]) for k in (
                "EI", "rhoA", "rhoI", "rhoA_dot", "rhoI_dot"))), Loads(**loads),
                terms={term}, negated=self.negated & {term},
                points=any(pair.field in POINT_FIELDS for pair in pairs), **kwargs)
            parts.append(Part(reads.matrix or _matrix_of(term), name, weight))
            systems.append(system)
        return parts, systems

    # -- weights ------------------------------------------------------------------------
    def weights(self, state: State, stiffness_scale: np.ndarray,
                normal_force_scale: np.ndarray) -> torch.Tensor:
        """Per-state weights of the parts: `n_states x n_parts` (states flattened
        sample-major from ``state``'s `n_samples x n_mach`; the two scales `n_samples`).
        """
        scalars = self.table.scalars(self.vehicle, state, stiffness_scale, normal_force_scale)
        return torch.as_tensor(self.table.weights([p.weight for p in self.parts], scalars),
                               dtype=DTYPE)

    # -- sums ---------------------------------------------------------------------------
    def _sum(self, w: torch.Tensor, parts: torch.Tensor, matrix: str,
             sets: torch.Tensor | None = None) -> torch.Tensor:
        """``sum_t w[:, t] parts[set, t]`` over the parts of ``matrix``, each state with
        its own set (``None``: the shared one), one vector-matrix product per state: a
        state's numbers do not depend on the batch it comes in, on any CPU (one matrix
        product over the batch sums in an order that its blocking, and a single row's
        switch to a vector product, change with the batch's size; the tests check the
        invariance bit for bit).
        """
        index = self.index[matrix]
        shape = parts.shape[2:]
        if index.stop == index.start:
            return torch.zeros(w.shape[0], *shape, dtype=parts.dtype)
        if sets is None:
            return _weighted_sum(w[:, index], parts[0, index]).reshape(w.shape[0], *shape)
        out = torch.empty(w.shape[0], *shape, dtype=parts.dtype)
        ones, counts = torch.unique(sets, return_counts=True)
        rows = torch.argsort(sets, stable=True)  # the states of each set, set by set
        for one, mine in zip(ones.tolist(), torch.split(rows, counts.tolist()), strict=True):
            out[mine] = _weighted_sum(w[mine, index], parts[one, index]).reshape(-1, *shape)
        return out

    def basis(self, sets: torch.Tensor | None) -> torch.Tensor:
        """Each state's basis ``Phi``: `ndof x k` shared, or `n_states x ndof x k` (one
        per state's set, from :meth:`sets`)."""
        return self.Phi[0] if sets is None else self.Phi[sets]

    def matrices(self, w: torch.Tensor, sets: torch.Tensor | None = None) -> Matrices:
        """Reduced ``M, C, K`` of the states with weights ``w`` (and sets ``sets``, from
        :meth:`sets`): each `batch x k x k`."""
        return Matrices(*(self._sum(w, self.R, m, sets) for m in "MCK"))

    def part(self, name: str, w: torch.Tensor, sets: torch.Tensor | None = None
             ) -> torch.Tensor:
        """The part ``name`` alone (e.g. ``C_AR``) of the states with weights ``w``:
        `batch x k x k` (zeros where the model form leaves it out)."""
        mine = [i for i, p in enumerate(self.parts) if p.name == name]
        k = self.R.shape[-1]
        if not mine:
            return torch.zeros(w.shape[0], k, k, dtype=DTYPE)
        R = self.R[0, mine[0]][None] if sets is None else self.R[sets, mine[0]]
        return w[:, mine[0], None, None] * R

    def coupling(self, w: torch.Tensor, sets: torch.Tensor | None = None) -> "AffineCoupling":
        return AffineCoupling(self, w, sets)


def _weighted_sum(w: torch.Tensor, parts: torch.Tensor) -> torch.Tensor:
    """``sum_t w[:, t] parts[t]``: ``w`` `batch x n_parts`, ``parts`` `n_parts x ...`;
    returns `batch x prod(...)`. A batched product of `1 x n_parts` rows with the same
    parts (not copied): each state's product has the same shape whatever the batch,
    so the same kernel and order of sums."""
    flat = parts.reshape(parts.shape[0], -1)
    return torch.bmm(w[:, None, :], flat.expand(w.shape[0], *flat.shape))[:, 0]


@dataclass(frozen=True)
class AffineCoupling:
    """:class:`fem.eigen.Coupling` of states given by their part weights (and sets)."""

    flight: ReducedFlight
    w: torch.Tensor
    sets: torch.Tensor | None = None

    def _sets(self, rows: torch.Tensor) -> torch.Tensor | None:
        return None if self.sets is None else self.sets[rows]

    def residuals(self, rows: torch.Tensor, y: torch.Tensor, yl: torch.Tensor,
                  z: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``(z^2 B_M + z B_C + B_K) y`` and ``(conj(z)^2 Bt_M + ...) yl``, with ``[B_X,
        Bt_X] = sum_t w_t [B_t, Bt_t]`` summed once per state (several eigenvalues of
        one state share it; both couplings in one product per state), in real
        arithmetic: one product of that sum with ``[[Re y, Im y, 0, 0], [0, 0, Re yl,
        Im yl]]`` gives all four."""
        f = self.flight
        unique, inverse = torch.unique(rows, return_inverse=True)
        distinct = unique.numel() == rows.numel()  # the usual: one eigenvalue per state
        states = rows if distinct else unique
        n, k = y.shape
        right = torch.zeros(n, 2 * k, 4, dtype=DTYPE)
        right[:, :k, 0], right[:, :k, 1] = y.real, y.imag
        right[:, k:, 2], right[:, k:, 3] = yl.real, yl.imag
        r = torch.zeros(n, f.couplings.shape[2], dtype=y.dtype)
        s = torch.zeros_like(r)
        power = {"M": z * z, "C": z, "K": torch.ones_like(z)}
        for matrix in "MCK":
            both = f._sum(self.w[states], f.couplings, matrix, self._sets(states))
            applied = torch.bmm(both if distinct else both[inverse], right)  # n x m x 4
            r += power[matrix][:, None] * torch.complex(applied[..., 0], applied[..., 1])
            s += power[matrix].conj()[:, None] * torch.complex(applied[..., 2], applied[..., 3])
        return r, s

    def diagonal(self, rows: torch.Tensor) -> Matrices:
        return Matrices(*(self.flight._sum(self.w[rows], self.flight.d, m, self._sets(rows))
                          for m in "MCK"))


def _project(X: torch.Tensor, Phi: torch.Tensor, Psi: torch.Tensor) -> tuple:
    """``R, B, Bt, d`` of parts ``X`` (`n_parts x ndof x ndof`) in one shared basis
    ``Phi`` (`ndof x k`) and its complement ``Psi``."""
    return (Phi.T @ X @ Phi, Psi.T @ X @ Phi, Psi.T @ X.transpose(1, 2) @ Phi,
            torch.einsum("ij,tij->tj", Psi, X @ Psi))


def _project_elements(mesh, E: torch.Tensor, Phi: torch.Tensor, Psi: torch.Tensor) -> tuple:
    """``R, B, Bt, d`` (each `g x n_parts x ...`) of element matrices ``E`` (`n_parts x
    g x n_elem x n_local x n_local`) in per-sample bases ``Phi`` (`g x ndof x k`) and
    complements ``Psi``: the three projections from the assembled matrices (thin
    products first), the diagonal element by element."""
    n_parts, g = E.shape[:2]
    n = mesh.ndof
    keep, index = (torch.as_tensor(a) for a in mesh.scatter_index)
    values = E.reshape(n_parts * g, -1)[:, keep]
    X = torch.zeros(n_parts * g, n * n, dtype=DTYPE).index_add_(1, index, values)
    X = X.reshape(n_parts, g, n, n).transpose(0, 1)  # g x n_parts x ndof x ndof
    Phi_t, Psi_t = Phi.transpose(1, 2)[:, None], Psi.transpose(1, 2)[:, None]
    right = X @ Phi[:, None]
    full = torch.zeros(g, mesh.n_dof_full, Psi.shape[-1], dtype=DTYPE)
    full[:, torch.as_tensor(mesh.free)] = Psi
    local = full[:, torch.as_tensor(mesh.element_dofs)]  # g x n_elem x n_local x m
    d = torch.stack([((E_t @ local) * local).sum(dim=(1, 2)) for E_t in E], dim=1)
    return (Phi_t @ right, Psi_t @ right, Psi_t @ (X.transpose(2, 3) @ Phi[:, None]), d)


def _bases(mesh, fields: Fields, k: int, frozen: torch.Tensor | None = None
           ) -> tuple[torch.Tensor, torch.Tensor]:
    """Each sample's first ``k`` stationary modes at lift-off and their complement.

    ``frozen``: a mass added to each (the tanks' liquid,
    :func:`fem.flight.definition.tanks.frozen_liquid`).
    """
    f = fields.values
    g = max((np.shape(f[k])[0] for k in fields.per_sample), default=1)
    t = lambda a: torch.as_tensor(np.broadcast_to(np.asarray(a, dtype=float),  # noqa: E731
                                                  (g, mesh.n_elem)).copy(), dtype=DTYPE)
    props = Properties(t(f["EI0"]), t(f["rhoA0"]), t(f["rhoI0"]))
    at_rest = assemble(mesh, props, terms={"M_T", "M_R", "K_E"})
    M = at_rest.M if frozen is None else at_rest.M + frozen
    _, modes = stationary_modes(M, at_rest.K)
    return modes[:, :, :k], modes[:, :, k:]


#: the table's inputs that are element properties (``EI_damping``: ``C_s``'s ``EI``)
PROPERTY_INPUTS = {"EI": "EI", "EI_damping": "EI", "rhoA": "rhoA", "rhoI": "rhoI",
                   "rhoA_dot": "rhoA_dot", "rhoI_dot": "rhoI_dot"}


def _matrix_of(term: str) -> str:
    from fem.terms import TERMS

    return TERMS[term].matrix if term in TERMS else "K"


def modal_basis(vehicle, k: int):
    """The reduced route's shared basis: the first ``k`` stationary modes at lift-off
    (:meth:`fem.eigen.ReducedBasis.of_beam`; with tanks, of the beam with its liquid
    frozen, :func:`fem.flight.definition.tanks.frozen_liquid`)."""
    if not vehicle.tanks:
        return ReducedBasis.of_beam(vehicle.mesh, Properties.of_mesh(vehicle.mesh), k)
    at_rest = assemble(vehicle.mesh, TABLE.at_rest(vehicle, np.ones(1)),
                       terms={"M_T", "M_R", "K_E"})
    return ReducedBasis.stationary(at_rest.M + frozen_liquid(vehicle), at_rest.K, k)
