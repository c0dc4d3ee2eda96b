"""A data book's plant at flight states: the modal form the loop reads.

Coordinates ``[z, theta, eta_1 .. eta_n, Gamma_1 .. Gamma_p]``: the drift ``z``, the
rigid pitch ``theta``, the bending modes scaled to unit generalised mass (``eta_j =
sqrt(M_j) q_j``) and the slosh pendulums' angles, so ``M = I`` and::

    z''     = 0                                   (the book's alpha = theta: decoupled)
    theta'' = mu_alpha theta - mu_c delta - sum_j mu_pj Gamma_j
    eta_j'' + 2 zeta_j omega_j eta_j' + omega_j^2 eta_j = T_c phi_j(x_g) / sqrt(M_j) delta
    Gamma_i'' + ... = CR-826's Eq. (75), its delta taken as -delta (:meth:`DataBook._slosh`)

and a sensor at ``x_s`` reads ``theta - sum_j phi_j'(x_s) / sqrt(M_j) eta_j`` (the
pendulums and the bending modes do not couple: CR-826 p. 55). The drift
is carried so that the rigid body has its four poles as a beam's has (two at the origin
here, unobserved and unforced: the classical short-period model), and the margins, the
locus and the closed loop read a data book exactly as they read a beam
(:func:`fem.flight.loop.control.assemble` on :class:`fem.flight.loop.parts.Readings`).

Between flight points every number is linear in the book's axis (time or Mach); a
mode's order is the book's at every point.
"""

import numpy as np
import torch

from fem.flight.databook.spec import DataBookSpec, databook_spec, is_databook
from fem.flight.definition.control_paths import block_numbers
from fem.flight.loop.control import assemble
from fem.flight.loop.law import Law, block_law
from fem.flight.loop.parts import LoopParts, Readings
from fem.matrices import DTYPE, Matrices
from lvstab.errors import InputError
from lvstab.schema import read_yaml

RIGID = 2  # z, theta


class DataBook:
    """A data-book vehicle (:class:`DataBookSpec`, SI) as arrays over its flight points."""

    def __init__(self, spec: DataBookSpec, overrides: dict[str, float] | None = None):
        self.spec = spec
        self.axis = spec.axis
        points = spec.flight_points
        self.points = np.array([getattr(p, self.axis) for p in points], dtype=float)
        self.n_modes = len(points[0].modes)
        mu = np.array([p.mu for p in points])
        c = spec.conventions
        table = {"mu_alpha": mu[:, 0], "mu_c": mu[:, 1],
                 "thrust": np.array([np.nan if p.thrust is None else p.thrust for p in points])}
        for name in ("frequency", "damping", "generalised_mass"):
            table[name] = np.array([[getattr(m, name) for m in p.modes] for p in points],
                                   dtype=float).reshape(len(points), self.n_modes)
        table["gimbal"] = c.displacement_sign * np.array(
            [[m.gimbal_displacement for m in p.modes] for p in points],
            dtype=float).reshape(len(points), self.n_modes)
        self.n_slosh = len(points[0].slosh)
        if self.n_slosh:
            for name in ("mass", "inertia", "normal_force_slope", "axial_acceleration"):
                table[name] = np.array([getattr(p, name) for p in points], dtype=float)
            for name in ("mass", "length", "hinge", "damping"):
                table[f"slosh_{name}"] = np.array(
                    [[getattr(m, name) for m in p.slosh] for p in points], dtype=float)
            table["slosh_frequency_scale"] = np.full(len(points), spec.slosh_frequency_scale)
        self.table = table
        self.control = spec.control
        if self.control is not None:
            for which in ("attitude_sensor", "rate_gyro"):
                name = getattr(self.control, which)
                table[which] = c.slope_sign * np.array(
                    [[m.slopes[name] for m in p.modes] for p in points],
                    dtype=float).reshape(len(points), self.n_modes)
            self.nominal = block_numbers(self.control, {})
        self.overrides = dict(overrides or {})
        unknown = [k for k in self.overrides if self.control is None or k not in self.nominal]
        if unknown:
            raise InputError(f"--set {unknown[0]}: no such control number; the data book's: "
                             + ", ".join(getattr(self, "nominal", {}) or ["none"]))

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def requirements(self) -> dict[str, float]:
        r = self.control.requirements
        names = ["rigid_gain_db", "rigid_phase_deg", "bending_gain_db", "bending_phase_deg"]
        if self.n_slosh:
            names += ["slosh_gain_db", "slosh_phase_deg"]
        return {n: float(getattr(r, n)) for n in names}

    def numbers(self, at: np.ndarray) -> dict[str, np.ndarray]:
        """Every number at axis values ``at`` (`batch`; within the book's points):
        linear between points."""
        at = np.asarray(at, dtype=float).reshape(-1)
        lo, hi = self.points[0], self.points[-1]
        if np.any((at < lo - 1e-9 * max(1.0, abs(lo))) | (at > hi + 1e-9 * max(1.0, abs(hi)))):
            raise InputError(f"--at: the data book's {self.axis} runs {lo:g}..{hi:g}")
        if self.points.size == 1:
            return {k: np.repeat(v[:1], at.size, axis=0) for k, v in self.table.items()}
        out = {}
        for k, v in self.table.items():
            cols = v.reshape(v.shape[0], -1)
            out[k] = np.stack([np.interp(at, self.points, cols[:, j])
                               for j in range(cols.shape[1])], axis=1).reshape(
                                   at.size, *v.shape[1:])
        return out

    @property
    def size(self) -> int:
        """Coordinates: drift, pitch, the bending modes, the slosh pendulums."""
        return RIGID + self.n_modes + self.n_slosh

    @property
    def coordinates(self) -> tuple[str, ...]:
        """What each coordinate is: ``rigid``, ``bending``, ``slosh`` (the margins
        name the poles by it)."""
        return ("rigid",) * RIGID + ("bending",) * self.n_modes + ("slosh",) * self.n_slosh

    def matrices(self, n: dict) -> Matrices:
        """``M = I``, ``C``, ``K`` (module docstring) at states ``n`` (:meth:`numbers`):
        `batch x size x size`."""
        batch, size, e = n["mu_alpha"].shape[0], self.size, RIGID + self.n_modes
        M = torch.eye(size, dtype=DTYPE).expand(batch, size, size).clone()
        C, K = np.zeros((batch, size, size)), np.zeros((batch, size, size))
        K[:, 1, 1] = -n["mu_alpha"]
        j = np.arange(RIGID, e)
        C[:, j, j] = 2 * n["damping"] * n["frequency"]
        K[:, j, j] = n["frequency"] ** 2
        if self.n_slosh:
            K[:, 1, e:], K[:, e:, 1], K[:, e:, e:], C[:, e:, e:] = self._slosh(n)
        t = lambda a: torch.as_tensor(a, dtype=DTYPE)  # noqa: E731
        return Matrices(M, t(C), t(K))

    def _slosh(self, n: dict) -> tuple[np.ndarray, ...]:
        """The pendulums' terms (CR-826 Eqs. 74-76, ``alpha = theta``): the pitch's
        ``K[theta, Gamma_j] = mu_pj``, the pendulums' ``K[Gamma_i, theta]`` and
        ``K[Gamma_i, Gamma_j]`` and their damping ``2 zeta_i omega_i`` at ``omega_i^2 =
        K[Gamma_i, Gamma_i]``, with ``mu_pj = m_pj l_pj U0_dot / I``."""
        m_p, length, hinge = n["slosh_mass"], n["slosh_length"], n["slosh_hinge"]
        a, m0 = n["axial_acceleration"][:, None], n["mass"][:, None]
        mu_p = m_p * hinge * a / n["inertia"][:, None]  # batch x p
        arm = (hinge - length) / length  # (l_i - L_i) / L_i
        L_alpha = n["normal_force_slope"][:, None]
        theta_row = mu_p
        gamma_theta = -(L_alpha / m0 / length + arm * n["mu_alpha"][:, None])
        gamma_gamma = ((m_p * a / m0)[:, None, :] / length[:, :, None]
                       + arm[:, :, None] * mu_p[:, None, :])
        p = m_p.shape[1]
        own = n["slosh_frequency_scale"][:, None] ** 2 * a / length  # the book's scale
        gamma_gamma = gamma_gamma + np.eye(p)[None] * own[:, :, None]
        omega = np.sqrt(np.clip(np.diagonal(gamma_gamma, axis1=1, axis2=2), 0.0, None))
        damping = np.eye(p)[None] * (2 * n["slosh_damping"] * omega)[:, :, None]
        return theta_row, gamma_theta, gamma_gamma, damping

    def readings(self, n: dict) -> Readings:
        """The gimbal's force and the sensors' readings (module docstring)."""
        batch, size, e = n["mu_alpha"].shape[0], self.size, RIGID + self.n_modes
        root = np.sqrt(n["generalised_mass"])
        G = np.zeros((batch, size, 2))
        G[:, 1, 0] = -n["mu_c"]
        G[:, RIGID:e, 0] = n["thrust"][:, None] * n["gimbal"] / root
        if self.n_slosh:  # Eq. 75's delta terms, lvstab's delta = -CR-826's
            length, hinge = n["slosh_length"], n["slosh_hinge"]
            G[:, e:, 0] = -(-n["thrust"][:, None] / n["mass"][:, None]
                            + (hinge - length) * n["mu_c"][:, None]) / length
        sensors = np.zeros((batch, 2, size))
        sensors[:, :, 1] = 1.0
        for row, which in enumerate(("attitude_sensor", "rate_gyro")):
            sensors[:, row, RIGID:e] = -n[which] / root
        phi = np.zeros((batch, size))
        phi[:, 1] = 1.0
        t = lambda a: torch.as_tensor(a, dtype=DTYPE)  # noqa: E731
        return Readings(t(np.nan_to_num(G)), t(sensors), t(phi), None, self.coordinates)

    def law(self, batch: int, overrides: dict[str, np.ndarray] | None = None) -> Law:
        """The control block's :class:`Law` at `batch` states (``overrides``: arrays by
        ``control/...`` path)."""
        if self.control is None:
            raise InputError("control: the data book has no control block (docs/control.md)")
        overrides = {**self.overrides, **(overrides or {})}

        def get(name: str) -> np.ndarray:
            key = f"control/{name}"
            if key in overrides:
                return np.broadcast_to(np.asarray(overrides[key], dtype=float), (batch,)).copy()
            return np.full(batch, self.nominal[key])
        return block_law(self.control, get, np.zeros(batch))

    def loop_parts(self, at: np.ndarray, overrides: dict | None = None
                   ) -> tuple[Matrices, LoopParts]:
        """The open loop's matrices and the loop at axis values ``at`` (`batch`)."""
        n = self.numbers(at)
        m = self.matrices(n)
        return m, assemble(self.law(len(np.atleast_1d(at)), overrides), m, self.readings(n))

    @property
    def omega1(self) -> float:
        """The first bending frequency at the first point (rad/s; 1 without modes): the
        scale of the closed loop's stability tolerance."""
        return float(self.table["frequency"][0, 0]) if self.n_modes else 1.0


def set_values(data: dict, values: dict[str, float]) -> dict:
    """The raw data-book ``data`` with each number at a path (``flight_points/1/modes/0/
    frequency``, ``flight_points/0/modes/0/slopes/SN966``, ...; in the file's units)
    replaced (the control block's numbers go to :class:`DataBook`'s overrides)."""
    import copy

    out = copy.deepcopy(data)
    for path, value in values.items():
        if path == SCALE and SCALE not in out:  # a number with a default, absent: added
            out[SCALE] = 1.0
        node, last = _place(out, path, "--set")
        node[last] = float(value)
    return out


SCALE = "slosh_frequency_scale"  # the one top-level number with a default


def number_at(data: dict, path: str, field: str = "--set") -> float:
    """The raw data book's number at ``path`` (an error naming ``field`` where there is
    none)."""
    if path == SCALE and SCALE not in data:
        return 1.0
    node, last = _place(data, path, field)
    return float(node[last])


def _place(data: dict, path: str, field: str) -> tuple:
    """The container holding the number at ``path`` and its key."""
    node, keys = data, path.split("/")
    try:
        for key in keys[:-1]:
            node = node[int(key)] if isinstance(node, list) else node[key]
        last = int(keys[-1]) if isinstance(node, list) else keys[-1]
        old = node[last]
    except (KeyError, IndexError, ValueError, TypeError):
        raise InputError(f"{field} {path}: no such number in the data book (paths like "
                         "flight_points/0/mu_c, flight_points/0/modes/0/frequency, "
                         "control/gain_scale)") from None
    if isinstance(old, bool) or not isinstance(old, int | float):
        raise InputError(f"{field} {path}: not a number in the data book (got {old!r})")
    return node, last


def load_book(path, values: dict[str, float] | None = None) -> DataBook:
    """A data-book vehicle from its file, with ``--set`` values applied."""
    data = read_yaml(path)
    if not is_databook(data):
        raise InputError(f"{path}: not a data-book vehicle (expected kind: databook)")
    values = values or {}
    control = {k: v for k, v in values.items() if k.startswith("control/")}
    data = set_values(data, {k: v for k, v in values.items() if k not in control})
    return DataBook(databook_spec(data, f"{path}: "), control)


def is_databook_file(path) -> bool:
    """Whether ``path`` names a data-book file (``kind: databook``); built-in names and
    files that do not parse are not."""
    from pathlib import Path

    p = Path(str(path))
    if path is None or not p.is_file():
        return False
    try:
        return is_databook(read_yaml(p))
    except InputError:
        return False
