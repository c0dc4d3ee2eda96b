"""The map from a flight state's parameters to its terms' coefficients, stated once.

Every parameter-dependent input of the assembler is a sum of (spatial field, per-state
weight) pairs (:data:`INPUTS`): ``EI = s EI_0`` (the named ``stiffness_scale`` ``s``),
``rhoA = rhoA_0 - b u`` (propellant burned ``b``), the axial force of eq 43 in five
pairs, the normal force slope times its scale, the follower forces. Each term's element
matrix is linear in the inputs it reads times a kinematic factor (:data:`BLOCKS`:
``K_A`` reads ``rhoA`` times ``c^2``). The full route
(:func:`fem.flight.ascent.states.flight_system`) sums the pairs into the assembler's inputs;
the reduced route (:class:`fem.flight.ascent.reduced.ReducedFlight`) builds one part per
(term, pair), projects it once and weighs it per state by the pair's weight times the
term's factor. Both read one :class:`Table`; so do ``vehicle_summary`` and
``thrust_sweep`` (:meth:`Table.at_rest`).

The damping rule: the mass unchanged, the undamped vehicle's first frequency at rest,
which sets the stiffness-proportional damping ``C_s = 2 zeta / omega_1 K_E``, is
``omega_1 sqrt(s)`` (:func:`damping_frequency`, the full route's); the reduced route's
weight of ``K_E(EI_0)`` is the same multiplied out (:func:`damping_weight`). A vehicle
path or a stiffness field changes ``EI_0`` and ``omega_1`` themselves (a sample's own
vehicle, :mod:`fem.flight.ascent.variants`) and the scale applies on top; the field
multiplies ``EI_0`` by ``exp(log_stiffness)`` element by element
(:func:`field_stiffness`).
"""

from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np
import torch

from fem.assembly import Properties
from fem.matrices import DTYPE


def field_stiffness(EI0, log_stiffness):
    """``EI_0 exp(g)`` of a lognormal stiffness field's values ``g`` (`n x n_elem`); a
    non-finite value leaves its element as it is (its sample is refused elsewhere)."""
    return EI0 * np.exp(np.where(np.isfinite(log_stiffness), log_stiffness, 0.0))


def damping_frequency(omega1, scale):
    """``omega_1`` of the stiffness-scaled vehicle: ``omega_1 sqrt(s)`` (``K_E`` linear
    in ``EI``, the mass unchanged)."""
    return omega1 * np.sqrt(scale)


def damping_weight(zeta, omega1, scale):
    """The weight of ``K_E0``'s damping part in the reduced route: ``C_s = 2 zeta /
    (omega_1 sqrt(s)) s K_E0 = 2 zeta sqrt(s) / omega_1 K_E0``."""
    return 2 * zeta * np.sqrt(scale) / omega1


def mass_ahead(mesh, rhoA: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``∫_0^x rhoA dx`` for element-wise constant ``rhoA`` (`... x n_elem`): `... x *x.shape`."""
    nodes = mesh.x_nodes
    cumulative = np.concatenate([np.zeros((*rhoA.shape[:-1], 1)),
                                 np.cumsum(rhoA * mesh.lengths, axis=-1)], axis=-1)
    element = np.clip(np.searchsorted(nodes, x, side="right") - 1, 0, mesh.n_elem - 1)
    return cumulative[..., element] + rhoA[..., element] * (x - nodes[element])


def normal_force_slopes(vehicle, fleet) -> np.ndarray:
    """Each sample's normal force slope at the quadrature points (`n x n_elem x
    n_quad`), from its own radii and trim angle (:meth:`Vehicle.aero_slope`)."""
    radii, alpha0 = fleet.full("radii"), fleet.full("alpha0")
    return np.stack([vehicle.aero_slope(r, a) for r, a in zip(radii, alpha0, strict=True)])


def follower_split(vehicle, state) -> tuple[np.ndarray, np.ndarray]:
    """Follower forces at the tail and at the motor front ``l_1`` (N, shaped as the state).

    ``paper``: all of ``f_t`` at the tail. ``consistent``: ``f_t - p_c A_c`` at the tail
    and the forward-closure force ``p_c A_c`` at ``l_1``, as ``P(x)`` implies.
    """
    closure = state.chamber_pressure * state.field("port_area")
    if vehicle.model.consistent_thrust:
        return state.thrust - closure, closure
    return state.thrust, np.zeros_like(closure)


# -- the coefficient table ----------------------------------------------------------------


@dataclass(frozen=True)
class Pair:
    """One summand of an assembler input: the spatial field ``field`` (a key of
    :func:`spatial_fields`) times the per-state scalar ``weight`` (a key of
    :func:`default_scalars`)."""

    field: str
    weight: str


@dataclass(frozen=True)
class Reads:
    """What a term's element matrix is linear in: the assembler inputs ``inputs`` (their
    pairs, zipped: every input a term reads has pairs of the same weights), the
    kinematic loads ``unit`` it needs (1 in its parts, their product the scalar
    ``factor`` per state), and for the reduced part the matrix it enters if not its
    own (``C_s`` is a ``C`` part built from ``K_E``'s element matrix)."""

    inputs: tuple[str, ...]
    factor: str = "one"
    unit: tuple[str, ...] = ()
    matrix: str | None = None


#: assembler input -> its pairs. ``EI = s EI_0`` (the named stiffness scale); the mass
#: per length ``rhoA = rhoA_0 - b u`` (``b`` the propellant burned, ``u`` the burning
#: elements' indicator over the burn length) and its rotary inertia ``rhoI = rhoA I``;
#: ``P(x) = f_s + p_x x + a (m_0(x) - b mu(x)) - p_c A_c [x > l_1]`` (eq 43, ``m_0``,
#: ``mu`` the mass ahead of ``x`` of ``rhoA_0`` and ``u``); the normal force slope times
#: its scale ``nfs``; the follower forces.
INPUTS: dict[str, tuple[Pair, ...]] = {
    "rhoA": (Pair("rhoA0", "one"), Pair("u", "minus_b")),
    "rhoI": (Pair("rhoI0", "one"), Pair("uI", "minus_b")),
    "EI": (Pair("EI0", "s"),),
    # C_s = 2 zeta / omega_1(s) K_E(s EI_0) (damping_frequency) = damping_weight K_E(EI_0)
    "EI_damping": (Pair("EI0", "damping"),),
    "rhoA_dot": (Pair("u", "minus_mdot"),),
    "rhoI_dot": (Pair("uI", "minus_mdot"),),
    "axial_force": (Pair("one", "f_s"), Pair("x", "p_x"), Pair("m0", "a"),
                    Pair("mu", "minus_a_b"), Pair("motor", "minus_closure"),
                    Pair("flow_ahead", "minus_a_t")),  # only with a tank on its own flow
    "normal_force_slope": (Pair("dCN", "nfs"),),
    "thrust": (Pair("unit", "tail"),),
    "interior_follower": (Pair("unit", "closure"),),
    "nose_force": (Pair("unit", "f_s"),),
}

#: the fields whose parts carry the mesh's point masses (fixed in flight: the lift-off
#: mass's pairs, weight one); every other part leaves them out
POINT_FIELDS = frozenset({"rhoA0", "rhoI0"})

#: the terms' reads, in blocks: the parts of one block are ordered pair by pair (the
#: reduced route's sums run in this order)
BLOCKS: tuple[dict[str, Reads], ...] = (
    {"M_T": Reads(("rhoA",)), "M_R": Reads(("rhoI",)),
     "K_A": Reads(("rhoA",), "c2", ("speed",)), "K_I": Reads(("rhoI",), "c2", ("speed",)),
     "C_1": Reads(("rhoA",), "c", ("speed",)), "C_2": Reads(("rhoI",), "c", ("speed",)),
     "K_a1": Reads(("rhoA",), "cdot", ("acceleration",)),
     "K_a2": Reads(("rhoI",), "cdot", ("acceleration",))},
    {"K_E": Reads(("EI",))},
    {"C_s": Reads(("EI_damping",), matrix="C")},
    {"K_w": Reads(("axial_force",))},
    {"K_AR": Reads(("normal_force_slope",), "q", ("dynamic_pressure",))},
    {"C_AR": Reads(("normal_force_slope",), "q_over_c", ("dynamic_pressure", "speed"))},
    {"C_rho": Reads(("rhoA_dot", "rhoI_dot"))},
    {"K_nc1": Reads(("thrust",))},
    {"K_nc1": Reads(("interior_follower",))},
    {"K_nc2": Reads(("nose_force",))},
)


def default_scalars(vehicle, state, stiffness_scale, normal_force_scale) -> dict:
    """The per-state scalars of the pairs and the terms' kinematic factors, each
    `n_states` (flattened sample-major from ``state``'s `n_samples x n_mach`; the two
    scales `n_samples`)."""
    m = state.mach.shape[1]
    flat = lambda a: np.asarray(a, dtype=float).reshape(-1)  # noqa: E731
    per_state = lambda a: np.broadcast_to(a, state.mach.shape).reshape(-1)  # noqa: E731
    c, b = flat(state.speed), flat(state.burned)
    s = np.repeat(stiffness_scale, m)
    a = flat(state.sensed_acceleration)
    q = flat(state.dynamic_pressure)
    fleet = state.fleet
    tail, closure = (flat(f) for f in follower_split(vehicle, state))
    if fleet is not None and {"zeta", "omega1"} & fleet.varied:
        damping = damping_weight(per_state(state.field("zeta")),
                                 per_state(state.field("omega1")), s)
    else:
        damping = damping_weight(vehicle.zeta, vehicle.omega1, s)
    port = vehicle.port_area if fleet is None else state.field("port_area")
    alpha0 = state.field("alpha0") if fleet is not None else vehicle.alpha0
    cx = c * per_state(np.cos(alpha0))  # the axis components (c itself at alpha0 = 0)
    return {
        "one": np.ones_like(c), "minus_b": -b, "s": s, "damping": damping,
        "f_s": flat(state.nose_drag), "p_x": flat(state.friction_per_length), "a": a,
        "minus_a_b": -a * b, "minus_closure": -flat(state.chamber_pressure * port),
        "minus_a_t": -a * flat(state.time),
        "nfs": np.repeat(normal_force_scale, m).astype(float),
        "minus_mdot": -flat(state.mass_flow), "tail": tail, "closure": closure,
        # the terms' kinematic factors (K_I takes c_x^2 at a trim angle: "cx2")
        "q": q, "q_over_c": np.where(cx > 0, q / np.where(cx > 0, cx, 1.0), 0.0),
        "c2": c * c, "cx2": cx * cx, "c": cx,
        "cdot": flat(state.acceleration) * per_state(np.cos(alpha0)),
    }


@dataclass(frozen=True)
class Table:
    """The map from a flight state's parameters to its terms' coefficients.

    ``inputs``: assembler input -> pairs (:data:`INPUTS`); ``blocks``: the terms' reads
    (:data:`BLOCKS`); ``scalars(vehicle, state, stiffness_scale, normal_force_scale)``:
    the per-state scalars (:func:`default_scalars`); ``extra_fields(vehicle)``:
    more spatial fields (shared by the samples) for new pairs (default none). A new
    uncertain parameter is a new scalar (and, if it has its own spatial shape, a field)
    and a new pair in the inputs it enters; a new term is a new entry of ``blocks``.
    """

    inputs: dict = field(default_factory=lambda: dict(INPUTS))
    blocks: tuple = BLOCKS
    scalars: Callable = default_scalars
    extra_fields: Callable | None = None  # (vehicle) -> {name: field}

    def with_pair(self, input_name: str, pair: Pair) -> "Table":
        """This table with ``pair`` added to ``input_name``'s sum."""
        return replace(self, inputs={**self.inputs,
                                     input_name: (*self.inputs[input_name], pair)})

    def parts(self, on: frozenset, *, level: bool, consistent: bool,
              damped: bool, present: frozenset | None = None
              ) -> list[tuple[str, str, Reads, tuple[Pair, ...], str]]:
        """The reduced route's parts: ``(name, term, reads, pairs, weight)``, one per
        (term, pair) of the terms ``on``, in the blocks' order. ``weight`` names the
        per-state weight: the pair's scalar times the term's factor (``K_I``'s ``c2`` is
        ``cx2`` off ``level``). ``present``: the spatial fields the vehicle has (a pair
        of a field it has not, such as ``flow_ahead`` without a tank on its own flow,
        makes no part)."""
        out = []
        for block in self.blocks:
            live = {t: r for t, r in block.items() if t in on
                    and (t != "C_s" or damped)
                    and (r.inputs != ("interior_follower",) or consistent)}
            if not live:
                continue
            depth = max(len(self.inputs[r.inputs[0]]) for r in live.values())
            for i in range(depth):
                for term, reads in live.items():
                    column = [self.inputs[name] for name in reads.inputs]
                    if i >= len(column[0]):
                        continue
                    pairs = tuple(c[i] for c in column)
                    if present is not None and pairs[0].field not in present:
                        continue
                    factor = "cx2" if term == "K_I" and not level else reads.factor
                    weight = pairs[0].weight if factor == "one" else f"{pairs[0].weight}*{factor}"
                    out.append((_part_name(term, reads, pairs[0], len(column[0])), term,
                                reads, pairs, weight))
        return out

    def weights(self, names: list[str], scalars: dict) -> np.ndarray:
        """The named weights (``scalar`` or ``scalar*factor``): `n_states x len(names)`."""
        def one(name: str) -> np.ndarray:
            scalar, _, factor = name.partition("*")
            return scalars[scalar] * scalars[factor] if factor else scalars[scalar]
        return np.stack([one(n) for n in names], axis=1)

    def input(self, name: str, fields: "Fields", scalars: dict,
              sample: np.ndarray | None = None) -> np.ndarray:
        """The full route's assembler input ``name`` of every state: the sum of its pairs,
        `n_states x` the field's shape (``sample``: each state's sample, indexing the
        fields held per sample; scalars `n_states`)."""
        total = 0.0
        for pair in self.inputs[name]:
            if pair.field not in fields.values:  # a field this vehicle has not
                continue
            f = fields.values[pair.field]
            own = pair.field in fields.per_sample
            f = f[sample] if own else np.asarray(f, dtype=float)[None]
            w = np.asarray(scalars[pair.weight], dtype=float)
            total = total + w.reshape(-1, *(1,) * (f.ndim - 1)) * f
        return total

    def properties(self, fields: "Fields", scalars: dict, sample: np.ndarray | None = None
                   ) -> Properties:
        """The element properties of every state (:meth:`input` of each): `n_states x
        n_elem` each."""
        t = lambda a: torch.as_tensor(np.asarray(a), dtype=DTYPE)  # noqa: E731
        return Properties(*(t(self.input(k, fields, scalars, sample)) for k in PROPERTIES))

    def at_rest(self, vehicle, stiffness_scale: np.ndarray, burned: "float | np.ndarray" = 0.0,
                fleet=None, sample: np.ndarray | None = None) -> Properties:
        """The vehicle's properties at rest (no mass flow) with ``burned`` kg of propellant
        gone (default none: lift-off), one row per stiffness scale (`n`); with ``fleet``
        (:class:`fem.flight.ascent.variants.Fleet`) each row is the fleet's sample ``sample``."""
        s = np.atleast_1d(np.asarray(stiffness_scale, dtype=float))
        zero = np.zeros_like(s)
        scalars = {"s": s, "one": np.ones_like(s),
                   "minus_b": -np.broadcast_to(np.asarray(burned, dtype=float), s.shape),
                   "minus_mdot": zero}
        return self.properties(spatial_fields(vehicle, fleet, table=self), scalars, sample)


#: the assembler's element properties, in :class:`fem.assembly.Properties`' order
PROPERTIES = ("EI", "rhoA", "rhoI", "rhoA_dot", "rhoI_dot")


@dataclass(frozen=True)
class Fields:
    """The spatial fields of the pairs (:func:`spatial_fields`): ``values`` by name,
    element fields `n_elem`, fields at the quadrature points `n_elem x n_quad` (or,
    for the names in ``per_sample``, one per sample: `g x ...`)."""

    values: dict
    per_sample: frozenset = frozenset()


def spatial_fields(vehicle, fleet=None, table: "Table | None" = None) -> Fields:
    """The vehicle's spatial fields, with ``fleet`` (:class:`fem.flight.ascent.variants.Fleet`)
    those its samples vary held per sample (`g x ...`): ``rhoA0``, ``rhoI0 = rhoA0 I``, the
    burn indicator ``u`` (1/m) and ``uI``, ``EI0`` (without the stiffness scale), the
    normal force slope ``dCN``, the masses ahead ``m0`` (the point masses' too), ``mu``,
    and at the quadrature
    points ``one``, ``x``, ``motor`` (``[x > l_1]``); ``unit`` (1) for point forces."""
    mesh = vehicle.mesh
    x = mesh.x_quad
    u = vehicle.beam_burn
    varied = frozenset() if fleet is None else fleet.varied

    def own(name: str, base: np.ndarray) -> np.ndarray:
        return np.ascontiguousarray(fleet.full(name)) if name in varied else base

    # the beam's own mass: the segments' less the tanks' liquid (their models carry it)
    rhoA0 = own("rhoA0", vehicle.rhoA0) - own("tank_liquid", vehicle.tank_liquid)
    inertia = own("I2_over_A", vehicle.I2_over_A)
    EI0 = own("EI0", mesh.element_values("EI"))
    dCN = (normal_force_slopes(vehicle, fleet) if {"radii", "alpha0"} & varied
           else vehicle.aero_slope())
    values = {"rhoA0": rhoA0, "rhoI0": rhoA0 * inertia, "u": u, "uI": u * inertia,
              "EI0": EI0, "dCN": dCN,
              "m0": (mass_ahead(mesh, rhoA0, x) + mesh.point_mass_ahead(x)
                     + _on_bottoms(vehicle, fleet, x, "liquid", vehicle.tanks)),
              "mu": mass_ahead(mesh, u, x) + sum(
                  t.share * (x > t.bottom) for t in vehicle.tanks if t.share),
              "one": np.ones_like(x), "x": x,
              "motor": (x > vehicle.motor_front).astype(float), "unit": 1.0}
    flows = [t for t in vehicle.tanks if vehicle.tank_values[f"tanks/{t.name}/flow"] > 0
             or (fleet is not None and f"tanks/{t.name}/flow" in varied)]
    if flows:  # the liquid a tank's own flow has taken off its bottom: sum F [x > x_b]
        values["flow_ahead"] = _on_bottoms(vehicle, fleet, x, "flow", flows)
    if table is not None and table.extra_fields is not None:
        values.update(table.extra_fields(vehicle))
    shared = {"rhoA0": 1, "rhoI0": 1, "uI": 1, "EI0": 1, "dCN": 2, "m0": 2, "flow_ahead": 2}
    return Fields(values, frozenset(k for k, nd in shared.items()
                                    if k in values and np.ndim(values[k]) > nd))


def _on_bottoms(vehicle, fleet, x: np.ndarray, number: str, tanks) -> np.ndarray | float:
    """``sum_tanks n [x > x_b]`` of the tanks' ``number`` ``n`` (``liquid``: the lift-off
    liquid ahead of ``x``, kg, each on its tank's bottom, where the axial acceleration's
    load goes into the structure; ``flow``: kg/s): `x.shape`, or `g x x.shape` where the
    fleet's samples have their own."""
    total = 0.0
    for tank in tanks:
        key = f"tanks/{tank.name}/{number}"
        value = (np.asarray(fleet.values[key], dtype=float)[(...,) + (None,) * x.ndim]
                 if fleet is not None and key in fleet.varied else vehicle.tank_values[key])
        total = total + value * (x > tank.bottom)
    return total


def _part_name(term: str, reads: Reads, pair: Pair, n_pairs: int) -> str:
    if term == "K_nc1":
        return "K_nc1[l_1]" if reads.inputs == ("interior_follower",) else "K_nc1[tail]"
    if n_pairs == 1:
        return term
    label = {"rhoI0": "rhoA0", "uI": "u"}.get(pair.field, pair.field)
    return f"{term}[{ {'one': '1'}.get(label, label) }]"


TABLE = Table()
