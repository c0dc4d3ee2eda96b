"""The kernel's eigen-solver: eigenvalues of many flight states of one vehicle at once,
on the reduced route (a stationary modal basis with the truncation correction near the
imaginary axis) or the full model, open or closed loop (:class:`Solver`)."""

import numpy as np
import torch

from fem.eigen import eigenvalues, near_axis_correction, sort_by_modulus, state_matrix
from fem.feedback import closed_loop
from fem.flight.ascent.coefficients import TABLE, Table
from fem.flight.ascent.parameters import Parameters
from fem.flight.ascent.reduced import ReducedFlight, modal_basis
from fem.flight.ascent.states import flight_system
from fem.flight.ascent.trajectory import Trajectories
from fem.flight.ascent.variants import STRUCTURE, Fleet
from fem.flight.definition.tanks import PaddedCoupling, augment, with_slosh
from fem.flight.definition.vehicle import Vehicle
from fem.flight.loop.control import Loop, assemble, centre_of_mass
from fem.terms import ALL_TERMS
from lvstab.errors import InputError

BAND = 1e-2  # near-axis band of the truncation correction, relative to |lambda|
MODES = 16  # stationary modes of the reduced basis (onsets within 3e-5 Mach of the full model)


class Solver:
    """Eigenvalues of flight states of one vehicle.

    ``method="reduced"``: the first ``k`` stationary modes of the vehicle at lift-off
    (shared by every sample: scaling ``EI`` leaves the modes unchanged; samples of a
    ``fleet`` whose structure differs get their own, :meth:`ReducedFlight.of_fleet`), the
    states' matrices summed from fixed parts (:class:`fem.flight.ascent.reduced.ReducedFlight`), and
    the truncation correction of every eigenvalue within ``band |lambda|`` of the
    imaginary axis (:func:`fem.eigen.near_axis_correction`). Only those can change
    their stability by the correction: with ``k = 16`` its estimate of the plain
    Galerkin error stays below 2.2e-3 |lambda| for the eight lowest elastic modes
    along the default vehicle's whole trajectory (7.7e-4 with ``k = 24``), so the band
    ``1e-2`` has a margin of more than four. ``method="full"``: the full model.
    """

    def __init__(self, vehicle: Vehicle, method: str = "reduced", k: int = MODES,
                 terms=ALL_TERMS, band: float = BAND, fleet: Fleet | None = None,
                 table: Table = TABLE, loop: bool | None = None):
        if method not in ("reduced", "full"):
            raise InputError(f"method: expected reduced | full, got {method!r}")
        self.vehicle, self.method, self.terms, self.band = vehicle, method, terms, band
        self.k, self.table = k, table
        closed = vehicle.spec.control is not None if loop is None else loop
        self.loop = Loop(vehicle) if closed else None
        if method == "reduced" and fleet is not None and fleet.varied & STRUCTURE:
            self.flight = ReducedFlight.of_fleet(vehicle, fleet, k, terms, table=table)
        elif method == "reduced":
            self.flight = ReducedFlight(vehicle, modal_basis(vehicle, k), terms, table)

    def __call__(self, params: Parameters, trajectory: Trajectories, rows: np.ndarray,
                 mach: np.ndarray, chunk: int = 2048) -> np.ndarray:
        """Eigenvalues of sample ``rows[i]`` at ``mach[i]`` (both `n`): `n x n_eig`,
        sorted by modulus; ``params`` resolved, ``trajectory`` of the same samples.
        """
        out = [self._solve(params, trajectory, rows[a : a + chunk], mach[a : a + chunk])
               for a in range(0, rows.size, chunk)]
        return np.concatenate(out) if out else np.zeros((0, 0), dtype=complex)

    @property
    def n_rigid(self) -> int:
        """The rigid-body branches exempt from the onset: none in the closed loop (it
        holds the attitude and the slosh; the translation's zero eigenvalue stays at
        round-off, below ``sigma_tol``); in the open loop the rigid body's and the
        tanks' slosh modes (below the bending modes: the loop's to hold, not a
        flexible mode's instability)."""
        if self.loop is not None:
            return 0
        return self.vehicle.mesh.n_rigid + sum(t.modes for t in self.vehicle.tanks)

    def _solve(self, p: Parameters, trajectory: Trajectories, rows: np.ndarray,
               mach: np.ndarray) -> np.ndarray:
        if self.loop is not None:
            return sort_by_modulus(torch.linalg.eigvals(
                self.closed_loop(p, trajectory, rows, mach)[0])).numpy()
        if self.method == "full":
            return eigenvalues(self.open_loop(p, trajectory, rows, mach)[0]).numpy()
        state, w, sets = self._weights(p, trajectory, rows, mach)
        reduced = self.flight.matrices(w, sets)
        coupling = self.flight.coupling(w, sets)
        if self.vehicle.tanks:
            reduced = augment(self.vehicle, state, reduced, self.flight.basis(sets))[0]
            coupling = PaddedCoupling(coupling, self.k)
        values = sort_by_modulus(torch.linalg.eigvals(state_matrix(reduced)))
        solution = near_axis_correction(reduced, coupling, values, n_rigid=self.n_rigid,
                                        band=self.band)
        return sort_by_modulus(solution.corrected).numpy()

    def _weights(self, p: Parameters, trajectory: Trajectories, rows: np.ndarray,
                 mach: np.ndarray) -> tuple:
        """The reduced route's states, part weights and sets of sample ``rows[i]`` at
        ``mach[i]``."""
        state = trajectory.at_mach(mach[:, None], rows)
        w = self.flight.weights(state, p.stiffness_scale[rows], p.normal_force_scale[rows])
        return state, w, self.flight.sets(state)

    def open_loop(self, p: Parameters, trajectory: Trajectories, rows: np.ndarray,
                  mach: np.ndarray) -> tuple:
        """The structure's matrices of sample ``rows[i]`` at ``mach[i]`` (each `n x n x n`:
        full dofs, or the reduced basis' modes; with tanks their slosh coordinates
        after them), that basis (``None``, `ndof x k` or `n x ndof x k`) and the states."""
        return self._open(p, trajectory, rows, mach)[:3]

    def _open(self, p: Parameters, trajectory: Trajectories, rows: np.ndarray,
              mach: np.ndarray) -> tuple:
        """:meth:`open_loop`'s three, and the readers of the slosh masses' stations
        (:func:`fem.flight.definition.tanks.augment`'s; ``None`` without tanks)."""
        if self.method == "full":
            batch = flight_system(self.vehicle, p, mach[:, None], trajectory, rows=rows,
                                  terms=self.terms, table=self.table)
            m, basis, state = batch.system.matrices(), None, batch.state
        else:
            state, w, sets = self._weights(p, trajectory, rows, mach)
            m, basis = self.flight.matrices(w, sets), self.flight.basis(sets)
        slosh = None
        if self.vehicle.tanks:  # the tanks' coordinates after the structure's
            m, _, slosh = augment(self.vehicle, state, m, basis)
        return m, basis, state, slosh

    def loop_parts(self, p: Parameters, trajectory: Trajectories, rows: np.ndarray,
                   mach: np.ndarray) -> tuple:
        """The open loop's matrices, the loop (:class:`fem.flight.loop.parts.LoopParts`) at
        sample ``rows[i]``, ``mach[i]``, and the states."""
        m, readings, law, state = self.plant(p, trajectory, rows, mach)
        return m, assemble(law, m, readings), state

    def plant(self, p: Parameters, trajectory: Trajectories, rows: np.ndarray,
              mach: np.ndarray) -> tuple:
        """What the loop is closed on at sample ``rows[i]``, ``mach[i]``: the open loop's
        matrices, the plant's :class:`fem.flight.loop.parts.Readings` (at the law's
        stations), the law (:class:`fem.flight.loop.law.Law`) and the states."""
        m, basis, state, slosh = self._open(p, trajectory, rows, mach)
        law = self.loop.law(state.fleet, np.arange(rows.size), np.asarray(mach, dtype=float))
        thrust = np.asarray(state.thrust, dtype=float).reshape(-1)
        x_cg = centre_of_mass(self.vehicle, state)
        readings = self.loop.readings(law, thrust, x_cg, basis)
        if slosh is not None:
            readings = with_slosh(readings, slosh, basis is not None)
        return m, readings, law, state

    def closed_loop(self, p: Parameters, trajectory: Trajectories, rows: np.ndarray,
                    mach: np.ndarray) -> tuple:
        """The closed loop's state matrices (`n x N x N`) and its loop parts."""
        m, parts, _ = self.loop_parts(p, trajectory, rows, mach)
        return closed_loop(m, parts.feedback()), parts

    def branch_label(self, p: Parameters, trajectory: Trajectories, row: int, mach: float,
                     value: complex) -> str:
        """What the closed-loop pole nearest ``value`` at ``mach`` is. A plant that names
        its poles (a vehicle with tanks) names it after the nearest open-loop pole
        (``rigid``, ``bending k``, ``slosh k``) or ``actuator`` where the block's own is
        nearer. Otherwise: ``actuator`` (the
        block's own poles: actuator, filters, delay) or ``bending k`` when it lies
        within 30 % (relative) of such an open-loop pole, the nearer one; otherwise by
        the largest share of its eigenvector's structural part in the stationary
        modes (the reduced route's own coordinates, the full route's projected):
        ``rigid`` for the two rigid modes, else ``bending k``."""
        rows, at = np.array([row]), np.array([mach])
        m, parts, _ = self.loop_parts(p, trajectory, rows, at)
        values, vectors = torch.linalg.eig(closed_loop(m, parts.feedback())[0])
        lam = complex(value)
        if parts.coordinates is not None:  # a plant that names its poles (tanks: slosh k)
            from fem.flight.loop.locus import _named

            poles, names = _named(m, parts)
            block = parts.block_poles()[0].numpy()
            d_block = np.abs(block - lam).min() if block.size else np.inf
            j = int(np.argmin(np.abs(poles - lam)))
            return "actuator" if d_block < abs(poles[j] - lam) else names[j]
        own = sort_by_modulus(torch.linalg.eigvals(state_matrix(m)))[0].numpy()
        elastic = own[4:]  # past the rigid body, by modulus: pairs of bending modes 1, 2, ...
        block = parts.block_poles()[0].numpy()
        relative = lambda poles: np.abs(poles - lam) / np.abs(poles)  # noqa: E731
        d_block = relative(block).min() if block.size else np.inf
        d_elastic = relative(elastic)
        if min(d_block, d_elastic.min()) < 0.3:
            if d_block < d_elastic.min():
                return "actuator"
            return f"bending {int(np.argmin(d_elastic)) // 2 + 1}"
        j = int(torch.argmin((values - lam).abs()))
        n = parts.G.shape[1]
        q = vectors[:n, j]
        if self.method == "full":
            basis = modal_basis(self.vehicle, self.k)
            q = (basis.Phi.T @ m.M[0]).to(q.dtype) @ q  # M-orthonormal modal amplitudes
        mode = int(torch.argmax(q.abs()))
        return "rigid" if mode < 2 else f"bending {mode - 1}"
