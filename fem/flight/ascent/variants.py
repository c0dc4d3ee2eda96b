"""Vehicle quantities as uncertain parameters: paths into a vehicle file, and the
per-sample vehicles (:class:`Fleet`) they make.

A path names a numeric field of the vehicle file by its keys, ``/``-separated, with
segments by their names: ``segments/stage 2/E_over_rho``, ``motor/area_ratio``,
``nose/half_angle_deg``. The segment name may be a shell-style pattern
(``segments/nose cone */mass_per_length``): every segment it matches takes the same
draw. A sample's vehicle is the vehicle file with the sample's values written in
(``scale``: the nominal value times the sample's value), so the file's own rules
hold: ``EI = rhoA (E/rho)(I2/A)`` follows ``mass_per_length`` too, and a
``radius`` left out follows ``I2_over_A``.

The samples of one analysis share the mesh (segment lengths, element counts, the
degree ``p``), the burning segments, the model form and the flight options: those
fields are not uncertain parameters here. A stiffness field (``log_stiffness``,
`n x n_elem`) multiplies each sample's ``EI`` element by element by
``exp(log_stiffness)``.
"""

import copy
import difflib
import fnmatch
from dataclasses import dataclass, field

import numpy as np
import torch
from pydantic import ValidationError

from fem.assembly import Properties, stationary_frequency
from fem.flight.ascent.coefficients import field_stiffness
from fem.flight.definition.control_paths import (
    control_numbers,
    control_paths,
    spec_value,
    write_value,
)
from fem.flight.definition.propulsion import Nozzle, NozzleBatch
from fem.flight.definition.spec import VehicleSpec
from fem.flight.definition.tanks import tank_paths
from fem.flight.definition.vehicle import Vehicle
from fem.matrices import DTYPE
from lvstab.errors import InputError, LvstabError

MASS_FIELDS = ("mass", "inertia")
SEGMENT_FIELDS = ("E_over_rho", "I2_over_A", "mass_per_length", "radius", "propellant_fraction")
BLOCK_FIELDS = {
    "nose": ("cone_length", "half_angle_deg"),
    "aerodynamics": ("reference_radius",),
    "motor": ("chamber_pressure", "chamber_temperature", "gamma", "molar_mass", "area_ratio",
              "target_thrust", "throat_area", "port_area"),
    "damping": ("energy_loss_per_cycle", "zeta"),
    "flight": ("alpha0_deg",),
}
NON_NUMERIC = {"name", "assumptions", "burning_segments", "gravity", "mach_reference", "model",
               "trajectory"}
FIXED = {  # numeric, but shared by every sample of an analysis
    "p": "the element degree changes the mesh, which the samples share",
    "length": "segment lengths change the mesh, which the samples share",
    "elements": "element counts change the mesh, which the samples share",
    "station": "a point mass's station picks its node of the mesh, which the samples share",
    "pitch_over_speed": "the trajectories of a campaign share their pitch-over",
    "pitch_over_deg": "the trajectories of a campaign share their pitch-over",
}


def _nominal(spec: VehicleSpec, block: str, name: str) -> float | None:
    if block == "control":
        return spec_value(spec, f"control/{name}")
    if block in ("masses", "tanks"):
        index, field = name.split("/")
        return getattr(getattr(spec, block)[int(index)], field)
    return getattr(getattr(spec, block), name)


def valid_paths(spec: VehicleSpec) -> list[str]:
    """Every path a parameter may name for this vehicle (fields the file leaves out
    that the file could give, ``radius`` and ``reference_radius``, included; of a
    pair such as ``target_thrust`` / ``throat_area`` only the one the file gives)."""
    paths = []
    for s in spec.segments:
        paths += [f"segments/{s.name}/{f}" for f in SEGMENT_FIELDS]
    for block, names in BLOCK_FIELDS.items():
        for name in names:
            paired = name in ("cone_length", "half_angle_deg", "target_thrust",
                              "throat_area", "energy_loss_per_cycle", "zeta")
            if paired and _nominal(spec, block, name) is None:
                continue
            paths.append(f"{block}/{name}")
    paths += [f"masses/{m.name}/{f}" for m in spec.masses for f in MASS_FIELDS]
    return paths + tank_paths(spec) + control_paths(spec)


@dataclass(frozen=True)
class Target:
    """Where a path's value goes: ``(block, name)`` or ``(segment index, name)`` entries."""

    path: str
    places: tuple[tuple[str | int, str], ...]

    def nominal(self, spec: VehicleSpec) -> list[float | None]:
        """The vehicle file's value at each place (``None``: left out)."""
        return [getattr(spec.segments[where], name) if isinstance(where, int)
                else _nominal(spec, where, name) for where, name in self.places]


def resolve(spec: VehicleSpec, path: str, *, scale: bool = False) -> Target:
    """The places ``path`` names in ``spec``; :class:`InputError` (one line, with the
    nearest valid paths) if it names none, a non-numeric field, a field the samples
    must share, or (with ``scale``) a field without a nominal value to scale.
    """
    valid = valid_paths(spec)
    keys = path.split("/")
    last = keys[-1]
    if keys[0] == "tanks" and last in ("bottom", "length", "modes", "segment", "drain"):
        raise InputError(f"{path}: not an uncertain parameter (a tank's place, size along "
                         "the axis and modes are shared by the samples)")
    if last in FIXED:
        raise InputError(f"{path}: not an uncertain parameter ({FIXED[last]})")
    if last in NON_NUMERIC or keys[0] == "model":
        raise InputError(f"{path}: not a numeric field of the vehicle file; uncertain "
                         "parameters are numbers")
    places: list[tuple[str | int, str]] = []
    if len(keys) == 3 and keys[0] == "segments" and last in SEGMENT_FIELDS:
        places = [(i, last) for i, s in enumerate(spec.segments)
                  if fnmatch.fnmatchcase(s.name, keys[1])]
    elif path in valid and keys[0] == "control":
        places = [("control", "/".join(keys[1:]))]
    elif path in valid and keys[0] in ("tanks", "masses"):  # listed by name: its index
        index = [item.name for item in getattr(spec, keys[0])].index(keys[1])
        places = [(keys[0], f"{index}/{last}")]
    elif path in valid:
        places = [(keys[0], last)]
    partner = {"cone_length": "half_angle_deg", "half_angle_deg": "cone_length",
               "target_thrust": "throat_area", "throat_area": "target_thrust",
               "energy_loss_per_cycle": "zeta", "zeta": "energy_loss_per_cycle"}
    if not places and len(keys) == 2 and f"{keys[0]}/{partner.get(last)}" in valid:
        raise InputError(f"{path}: the vehicle file gives {keys[0]}/{partner[last]} instead "
                         f"(exactly one of the two); vary {keys[0]}/{partner[last]}")
    if not places:
        near = difflib.get_close_matches(path, valid, n=3, cutoff=0.5)
        hint = f"nearest: {', '.join(near)}" if near else f"valid: {', '.join(valid[:6])}, ..."
        raise InputError(f"{path}: no such numeric field in the vehicle file; {hint}")
    target = Target(path, tuple(places))
    if scale and any(v is None for v in target.nominal(spec)):
        raise InputError(f"{path}: scale: true needs a nominal value, and the vehicle file "
                         "gives none (the value is derived); give absolute values instead")
    return target


@dataclass(frozen=True)
class Variants:
    """Per-sample vehicle changes: ``values[path]`` (`n`, absolute, or multipliers of
    the file's value for the paths in ``scaled``) and ``log_stiffness`` (`n x n_elem`,
    ``EI`` times ``exp`` of it; ``None``: none); ``directions`` name the log-stiffness
    directions (`n_elem` each: a field coefficient's ``d log EI / d xi``) whose
    ``dM*/dxi`` the onset gradient reports beside the others.
    """

    values: dict[str, np.ndarray] = field(default_factory=dict)
    scaled: frozenset[str] = frozenset()
    log_stiffness: np.ndarray | None = None
    directions: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def size(self) -> int | None:
        sizes = [np.atleast_1d(v).size for v in self.values.values()]
        if self.log_stiffness is not None:
            sizes.append(np.atleast_2d(self.log_stiffness).shape[0])
        return max(sizes) if sizes else None

    def take(self, index) -> "Variants":
        """The samples at ``index``."""
        n = self.size or 1
        values = {k: np.broadcast_to(np.atleast_1d(np.asarray(v, dtype=float)), (n,))[index]
                  for k, v in self.values.items()}
        log = None if self.log_stiffness is None else np.broadcast_to(
            np.atleast_2d(self.log_stiffness), (n, np.shape(self.log_stiffness)[-1]))[index]
        return Variants(values, self.scaled, log, self.directions)


ELEMENT_FIELDS = ("EI0", "rhoA0", "I2_over_A", "radii", "tank_liquid")
STRUCTURE = frozenset({*ELEMENT_FIELDS, "alpha0"})  # samples get their own modes and parts


@dataclass(frozen=True)
class Fleet:
    """The vehicles of `n` samples: what differs between them, everything else the
    base vehicle's.

    Element fields (``EI0`` without ``stiffness_scale``, ``rhoA0``, ``I2_over_A``,
    ``radii``): `n x n_elem` where they differ from the base vehicle, else the base's
    `n_elem`; scalars (mass, propellant mass, cone half angle, areas, port area,
    damping ratio, ``omega_1`` at nominal ``EI``): `n` or the base's float; the
    nozzle: a :class:`fem.flight.definition.propulsion.NozzleBatch` or the base's
    :class:`fem.flight.definition.propulsion.Nozzle`. ``varied``: the names that differ;
    ``ids``: each sample's index in the fleet it was taken from (`n`).
    """

    base: Vehicle
    n: int
    values: dict[str, object]
    nozzle: Nozzle | NozzleBatch
    varied: frozenset[str]
    ids: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.ids is None:
            object.__setattr__(self, "ids", np.arange(self.n))

    @classmethod
    def of(cls, vehicle: Vehicle, n: int = 1) -> "Fleet":
        """``n`` copies of ``vehicle``."""
        return cls(vehicle, n, _fields(vehicle), vehicle.nozzle, frozenset())

    def rows(self, name: str, rows: np.ndarray | None = None) -> np.ndarray | float:
        """Field ``name`` of the samples ``rows`` (default all): `n_rows [x n_elem]`, or
        the shared value as it is."""
        value = self.values[name]
        if name not in self.varied:
            return value
        return value if rows is None else value[np.asarray(rows)]

    def full(self, name: str, rows: np.ndarray | None = None) -> np.ndarray:
        """Field ``name`` of the samples ``rows`` broadcast to `n_rows [x n_elem]`."""
        n = self.n if rows is None else np.asarray(rows).size
        value = np.asarray(self.rows(name, rows), dtype=float)
        shape = (n, self.base.mesh.n_elem) if name in ELEMENT_FIELDS else (n,)
        return np.broadcast_to(value, shape)

    def take(self, index) -> "Fleet":
        """The samples at ``index``."""
        index = np.atleast_1d(np.arange(self.n)[index])
        values = {k: (v[index] if k in self.varied else v) for k, v in self.values.items()}
        nozzle = self.nozzle.take(index) if isinstance(self.nozzle, NozzleBatch) else self.nozzle
        return Fleet(self.base, int(index.size), values, nozzle, self.varied, self.ids[index])


def _fields(v: Vehicle, omega1: bool = True) -> dict[str, object]:
    out = {"chamber_pressure": v.chamber_pressure, "EI0": v.mesh.element_values("EI"),
           "rhoA0": v.rhoA0, "I2_over_A": v.I2_over_A, "radii": v.element_radii,
           "mass": v.mass, "propellant_mass": v.propellant_mass,
           "cone_half_angle_deg": v.cone_half_angle_deg, "reference_area": v.reference_area,
           "wetted_area": v.wetted_area, "port_area": v.port_area, "zeta": v.zeta,
           "alpha0": v.alpha0, "tank_liquid": v.tank_liquid, **v.tank_values,
           **control_numbers(v.spec)}
    if omega1:
        out["omega1"] = v.omega1
    return out


def _sample_spec(base: dict, spec: VehicleSpec, targets: list[Target],
                 values: list[float], scaled: list[bool]) -> VehicleSpec:
    data = {**base, "segments": [dict(s) for s in base["segments"]],
            "masses": [dict(m) for m in base.get("masses", [])],
            "tanks": [dict(t) for t in base.get("tanks", [])]}
    for key in BLOCK_FIELDS:
        data[key] = dict(base[key])
    if base.get("control") is not None:
        data["control"] = copy.deepcopy(base["control"])
    for target, value, scale in zip(targets, values, scaled, strict=True):
        for (where, name), nominal in zip(target.places, target.nominal(spec), strict=True):
            new = float(value) * nominal if scale else float(value)
            if isinstance(where, int):
                data["segments"][where][name] = new
            elif where == "control":
                write_value(data, f"control/{name}", new)
            elif where in ("masses", "tanks"):
                index, field = name.split("/")
                data[where][int(index)][field] = new
            else:
                data[where][name] = new
    return VehicleSpec.model_validate(data)


def with_values(vehicle: Vehicle, values: dict[str, float]) -> Vehicle:
    """The vehicle with ``values`` (path: absolute value) written into its file; a bad
    path or value is a one-line :class:`InputError`."""
    if not values:
        return vehicle
    spec = vehicle.spec
    targets = [resolve(spec, path) for path in values]
    try:
        return Vehicle(_sample_spec(spec.model_dump(), spec, targets, list(values.values()),
                                    [False] * len(values)))
    except ValidationError as exc:
        raise InputError(_one_line(exc, spec)) from None


def _one_line(exc: Exception, spec: VehicleSpec) -> str:
    """The first problem, by path (``segments/<name>/<field>``) where it is a field's."""
    if isinstance(exc, ValidationError):
        error = exc.errors()[0]
        loc = list(error["loc"])
        if len(loc) >= 2 and loc[0] == "segments" and isinstance(loc[1], int):
            loc[1] = spec.segments[loc[1]].name
        where = "/".join(str(p) for p in loc) or "vehicle"
        got = f" (got {error['input']!r})" if not isinstance(error.get("input"), dict) else ""
        return f"{where}: {error['msg']}{got}"[:200]
    return str(exc).splitlines()[0][:200]


def build_fleet(vehicle: Vehicle, variants: Variants | None, n: int
                ) -> tuple[Fleet, np.ndarray]:
    """The vehicles of ``n`` samples and per sample what makes its vehicle invalid
    (`n` messages, ``""`` where nothing does); invalid samples get the base vehicle.
    """
    messages = np.full(n, "", dtype=object)
    if variants is None or (not variants.values and variants.log_stiffness is None):
        return Fleet.of(vehicle, n), messages
    spec = vehicle.spec
    targets = [resolve(spec, path, scale=path in variants.scaled) for path in variants.values]
    for t in targets:
        if t.places[0][0] == "masses":  # the mesh holds them, and the samples share it
            raise InputError(f"{t.path}: the samples of an analysis share their point masses "
                             "(they sit in the shared mesh); not an uncertain parameter yet "
                             "(--set changes one vehicle's)")
    arrays = [np.broadcast_to(np.atleast_1d(np.asarray(v, dtype=float)), (n,))
              for v in variants.values.values()]
    scaled = [path in variants.scaled for path in variants.values]
    base = spec.model_dump()
    nominal = _fields(vehicle)
    rows = {k: [] for k in nominal}
    nozzles = []
    motor_varies = any(t.places[0][0] == "motor" for t in targets)
    for i in range(n):
        sample = vehicle
        try:
            if targets:
                bad = [(t.path, a[i]) for t, a in zip(targets, arrays, strict=True)
                       if not np.isfinite(a[i])]
                if bad:
                    raise InputError(f"{bad[0][0]}: expected a finite number, got {bad[0][1]}")
                sample = Vehicle(_sample_spec(base, spec, targets, [a[i] for a in arrays],
                                              scaled))
                if not np.array_equal(sample.burning, vehicle.burning):
                    raise InputError("segments: a sample changes which elements burn "
                                     "(propellant_fraction 0 in a burning segment)")
            values = _fields(sample, omega1=False)
            nozzle = sample.nozzle if motor_varies else vehicle.nozzle
        except (LvstabError, ValidationError, ValueError) as exc:
            messages[i] = _one_line(exc, spec)
            values, nozzle = _fields(vehicle, omega1=False), vehicle.nozzle
        for k, v in values.items():
            rows[k].append(v)
        nozzles.append(nozzle)
    stacked = {k: np.array(v, dtype=float) for k, v in rows.items() if k != "omega1"}
    if variants.log_stiffness is not None:
        log = np.broadcast_to(np.atleast_2d(np.asarray(variants.log_stiffness, dtype=float)),
                              (n, vehicle.mesh.n_elem))
        bad = ~np.all(np.isfinite(log), axis=1) & (messages == "")
        messages[bad] = "fields.stiffness: non-finite field values"
        stacked["EI0"] = field_stiffness(stacked["EI0"], log)
    varied = frozenset(k for k, v in stacked.items()  # NaN: a control default's rule
                       if not np.all((v == np.asarray(nominal[k])[None])
                                     | (np.isnan(v) & np.isnan(np.asarray(nominal[k])[None]))))
    values = {k: (stacked[k] if k in varied else nominal[k]) for k in stacked}
    if varied & {"EI0", "rhoA0", "I2_over_A"}:
        mesh = vehicle.mesh
        full = {k: np.broadcast_to(np.asarray(values[k], dtype=float), (n, mesh.n_elem))
                for k in ("EI0", "rhoA0", "I2_over_A")}
        t = lambda a: torch.as_tensor(np.array(a, dtype=float), dtype=DTYPE)  # noqa: E731
        props = Properties(t(full["EI0"]), t(full["rhoA0"]), t(full["rhoA0"] * full["I2_over_A"]))
        values["omega1"] = stationary_frequency(mesh, props).numpy().astype(float)
        varied = varied | {"omega1"}
    else:
        values["omega1"] = nominal["omega1"]
    nozzle = NozzleBatch.of(nozzles) if motor_varies else vehicle.nozzle
    return Fleet(vehicle, n, values, nozzle, varied), messages



def with_vehicles(vehicle, params):
    """``params`` on their own vehicles (the fleet their variants make) and resolved
    against the vehicle's chamber pressure; a one-line error naming the first sample
    that makes no vehicle."""
    from lvstab.errors import InputError

    if params.variants is None:
        return params.resolved(vehicle.chamber_pressure)
    fleet, messages = build_fleet(vehicle, params.variants, params.size)
    bad = np.flatnonzero(messages != "")
    if bad.size:
        raise InputError(f"parameters: sample {int(bad[0])} makes no vehicle: "
                         f"{messages[bad[0]]}")
    return params.with_fleet(fleet).resolved(vehicle.chamber_pressure)
