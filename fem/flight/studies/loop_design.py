"""Many loop designs scored on one frozen plant: the cheap route of ``lvstab design``.

A design variable of the control law alone (a gain, the schedule's ``design/...``
numbers, ``gain_scale``, the actuator, a filter's numbers, the delay, the integrator,
the rate gyro's dynamics: :func:`is_law_path`) leaves the plant unchanged. At every
sample and flight state the open loop's matrices, the plant's readings (force shapes,
sensor rows, the rigid motions) and its modal form (poles and residues: one
eigen-decomposition per state) are therefore computed once (:class:`FrozenPlant`), and
each design only assembles its law on them (:func:`fem.flight.loop.control.assemble`:
the scheduled gains from the stored matrices), reads its loop ``L`` from the stored
modal form (:func:`fem.flight.loop.margins.state_margins` with ``modal``) and decides
its closed loop's stability by the closed loop's eigenvalues (from the stored open
loop and the design's block). A design may also add filters (a structural choice):
the readings do not depend on them. The full route, every design's vehicle built and
its margins computed from scratch (:func:`full_margins`), gives the same margins to
round-off (tests/fem/test_loop_design.py).

Shapes: `n` samples, `k` flight states each, the states flattened sample-major
(`n * k`).
"""

from dataclasses import dataclass

import numpy as np
import torch

from fem.flight.ascent.parameters import Parameters
from fem.flight.ascent.states import trajectories
from fem.flight.ascent.variants import build_fleet, with_values, with_vehicles
from fem.flight.definition.control_paths import block_numbers, control_numbers
from fem.flight.definition.vehicle import Vehicle
from fem.flight.loop.control import assemble
from fem.flight.loop.law import Law, block_law
from fem.flight.loop.margins import frequency_grid
from fem.flight.loop.parts import Readings
from fem.flight.loop.residues import Residues, residues
from fem.flight.loop.responses import command_steps
from fem.flight.loop.trajectory_margins import TrajectoryMargins, margins_at, trajectory_margins
from fem.flight.search.solver import MODES, Solver
from fem.flight.studies.margin_studies import mach_grid
from fem.matrices import Matrices
from lvstab.errors import InputError

LAW_PATHS = ("gains/", "gain_scale", "design/", "actuator/", "filters/", "delay", "integral",
             "rate_gyro_dynamics/")


def is_law_path(path: str) -> bool:
    """Whether a ``control/...`` path is a number of the law alone (not a station, the
    nozzle or anything of the structure), so that the plant stays as it is."""
    rest = path.removeprefix("control/")
    return path.startswith("control/") and any(
        rest == p or (p.endswith("/") and rest.startswith(p)) for p in LAW_PATHS)


@dataclass
class FrozenPlant:
    """The plant of `n` samples at `k` flight states each, frozen for many laws: the open
    loop's matrices ``m`` (`n k` states), the plant's ``readings``, its modal form
    ``modal`` (the nominal law's parts in it), the states' axis values ``at`` (`n x k`:
    Mach, or a data book's time), the margins' ``requirements``, the stability tolerance's
    ``scale`` (rad/s) and the law's numbers: ``control`` (the block's spec), ``stations``
    (gimbal, sensor, gyro per state, or None for a data book) and ``numbers(path)``
    (`n k`: the value of a ``control/...`` path at each state under the nominal law, the
    samples' own where they vary it; ``KeyError`` for a number the block has none of)."""

    m: Matrices
    readings: Readings
    modal: Residues
    at: np.ndarray
    requirements: dict
    scale: float
    control: object
    stations: tuple | None
    numbers: object
    axis: str = "mach"

    @classmethod
    def of_vehicle(cls, vehicle: Vehicle, params: Parameters, *, mach_min: float = 0.05,
                   mach_max: float = 2.8, points: int = 30, method: str = "reduced",
                   k: int = MODES, at: np.ndarray | None = None) -> "FrozenPlant":
        """A segment vehicle's plant at ``points`` states of each sample of ``params``
        (its vehicle paths per sample, :func:`fem.flight.ascent.variants.build_fleet`)
        from ``mach_min`` to the sample's end, or at the Mach numbers ``at`` (each
        before every sample's burnout)."""
        if vehicle.spec.control is None:
            raise InputError("vehicle: the vehicle file has no control block (docs/control.md)")
        p = with_vehicles(vehicle, params)
        solver = Solver(vehicle, method, k, fleet=p.fleet, loop=True)
        traj = trajectories(vehicle, p)
        if at is None:
            grid = mach_grid(vehicle, p, mach_min, mach_max, points, traj)
        else:
            grid = np.tile(np.asarray(at, dtype=float), (p.size, 1))
            late = grid[:, -1] >= traj.burnout_mach
            if late.any():
                raise InputError(f"at: Mach {grid.max():g} is past the burnout (Mach "
                                 f"{float(traj.burnout_mach.min()):.3f}) of "
                                 f"{int(late.sum())} of {p.size} samples")
        points = grid.shape[1]
        rows = np.repeat(np.arange(p.size), points)
        m, readings, law, state = solver.plant(p, traj, rows, grid.reshape(-1))
        nominal = control_numbers(vehicle.spec)

        def numbers(path: str) -> np.ndarray:
            if state.fleet is not None and path in state.fleet.varied:  # held per state
                return np.asarray(state.fleet.values[path], dtype=float)
            return np.full(rows.size, nominal[path])

        modal = _kept(residues(m, assemble(law, m, readings)))
        stations = (law.gimbal, law.attitude_sensor, law.rate_gyro)
        return cls(m, readings, modal, grid, solver.loop.requirements, vehicle.omega1,
                   vehicle.spec.control, stations, numbers)

    @classmethod
    def of_books(cls, books: list, at: np.ndarray | None = None) -> "FrozenPlant":
        """The plant of `n` data books (one sample each: a campaign's book with its
        sample's numbers, :func:`fem.flight.databook.plant.set_values`) at their flight
        points (or ``at``): the same coordinates and control block in each."""
        first = books[0]
        at = first.points.copy() if at is None else np.asarray(at, dtype=float)
        tables = [b.numbers(at) for b in books]
        parts = [(b.matrices(n), b.readings(n)) for b, n in zip(books, tables, strict=True)]
        m = Matrices(*(torch.cat([getattr(x, name) for x, _ in parts])
                       for name in ("M", "C", "K")))
        readings = Readings(torch.cat([r.G for _, r in parts]),
                            torch.cat([r.sensors for _, r in parts]),
                            torch.cat([r.phi for _, r in parts]), None, first.coordinates)
        nominal = [{**b.nominal, **b.overrides} for b in books]

        def numbers(path: str) -> np.ndarray:
            return np.repeat([float(n[path]) for n in nominal], at.size)

        law = block_law(first.control, lambda name: numbers(f"control/{name}"),
                        np.zeros(len(books) * at.size))
        modal = _kept(residues(m, assemble(law, m, readings)))
        return cls(m, readings, modal, np.tile(at, (len(books), 1)), first.requirements,
                   first.omega1, first.control, None, numbers, first.axis)

    @property
    def size(self) -> tuple[int, int]:
        """``(n, k)``: samples and flight states each."""
        return self.at.shape

    def law(self, values: dict | None = None, control=None) -> Law:
        """The law at every state with the design's ``values`` (``control/...`` path ->
        a number, or `n` numbers: one per sample) over the nominal ones, for the block
        ``control`` (default the plant's own; a design that adds filters gives its
        own block: their nominal numbers are its)."""
        values = dict(values or {})
        control = self.control if control is None else control
        own = block_numbers(control, {})
        n, k = self.size
        sample = np.repeat(np.arange(n), k)

        def get(name: str) -> np.ndarray:
            key = f"control/{name}"
            if key in values:
                v = np.asarray(values[key], dtype=float)
                return np.full(n * k, float(v)) if v.ndim == 0 else v[sample]
            try:
                return self.numbers(key)  # the plant's: nominal, or the samples' own
            except KeyError:  # a filter the design adds: its block's number
                return np.full(n * k, own[key])

        mach = self.at.reshape(-1) if self.axis == "mach" else np.zeros(n * k)
        return block_law(control, get, mach, self.stations)

    def steps(self, t: np.ndarray, values: dict | None = None, control=None) -> dict:
        """The attitude command's step response of the law with ``values`` (:meth:`law`)
        at every state (:func:`fem.flight.loop.responses.command_steps`; `n k` rows)."""
        return command_steps(self.m, assemble(self.law(values, control), self.m,
                                              self.readings), t)

    def margins(self, values: dict | None = None, control=None) -> TrajectoryMargins:
        """The margins of the law with ``values`` (:meth:`law`) at every state: the
        plant's stored modal form, the design's law, the closed loop's eigenvalues."""
        parts = assemble(self.law(values, control), self.m, self.readings)
        return margins_at(self.m, parts, self.at, self.requirements, self.scale,
                          axis=self.axis, modal=self.modal)


def _kept(modal: Residues) -> Residues:
    """The plant's modal form with its structure's part on the margins' grid kept."""
    return modal.with_axis(torch.as_tensor(frequency_grid(modal)))


def full_margins(vehicle: Vehicle, params: Parameters, values: dict, *,
                 mach_min: float = 0.05, mach_max: float = 2.8, points: int = 30,
                 method: str = "reduced", k: int = MODES) -> TrajectoryMargins:
    """The full route: the design's ``values`` (``control/...`` path -> number) written
    into the vehicle file (:func:`fem.flight.ascent.variants.with_values`), that vehicle
    built, and its margins computed from scratch at the same states."""
    designed = with_values(vehicle, values)
    fleet = None
    if params.variants is not None:
        fleet, _ = build_fleet(designed, params.variants, params.size)
    p = (params if fleet is None else params.with_fleet(fleet)).resolved(
        designed.chamber_pressure)
    solver = Solver(designed, method, k, fleet=p.fleet, loop=True)
    traj = trajectories(designed, p)
    grid = mach_grid(designed, p, mach_min, mach_max, points, traj)
    return trajectory_margins(solver, p, grid, trajectory=traj)
