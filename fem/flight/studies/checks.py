"""Validation cases of the vehicle model: the rigid body under each thrust split.

The free vehicle at lift-off (Mach 0, full thrust) with the aerodynamic,
velocity-induced and mass-rate terms off keeps ``M_T, M_R, K_E, K_w, K_nc1, K_nc2``
and ``C_s``. Under the consistent split its four rigid-body eigenvalues stay at zero
(round-off scatter only); under the paper's, the follower ``p_c A_c`` acts at the tail
instead of at the motor front ``l_1``: a restoring couple ``p_c A_c (l - l_1) theta``,
so the rigid pitch pair sits at ``+-i (p_c A_c (l - l_1) / J_cg)^(1/2)``, lowered by the
vehicle's flexibility (2.4 % at the nominal stiffness, falling as ``1 / EI``).
"""

import numpy as np

from fem.assembly import Properties
from fem.eigen import ReducedBasis, eigenvalues
from fem.flight.ascent.parameters import Parameters
from fem.flight.ascent.states import flight_system, trajectories
from fem.flight.definition.model_form import VELOCITY_TERMS
from fem.flight.definition.vehicle import Vehicle, default_vehicle
from fem.stability import rigid_mask
from fem.terms import ALL_TERMS
from fem.validation import Result, _result, bound, references

STRUCTURE_AND_THRUST = tuple(t for t in ALL_TERMS
                             if t not in (*VELOCITY_TERMS, "C_rho", "K_AR", "C_AR"))


def rigid_eigenvalues(vehicle: Vehicle, stiffness_scale: float = 1.0, *,
                      modes: int | None = None) -> np.ndarray:
    """The ``2 n_rigid`` eigenvalues nearest zero at lift-off, structure and thrust only:
    of the full model, or with ``modes`` of the model in the first ``modes`` stationary
    modes (which hold the rigid-body modes exactly).

    Under consistent loads the rigid block is nilpotent (a rotation accelerates the
    vehicle sideways, ``T'' = -a theta``, a chain of four), so round-off of size ``e``
    moves its eigenvalues by about ``(e ||A||)^(1/4)``: 0.037 rad/s in the full model,
    whose ``||A||`` carries the highest element modes, and 0.013 in 24 modes.
    """
    p = Parameters(stiffness_scale=stiffness_scale).resolved(vehicle.chamber_pressure)
    batch = flight_system(vehicle, p, np.array([0.0]), trajectories(vehicle, p),
                          terms=STRUCTURE_AND_THRUST)
    if modes is None:
        matrices = batch.system.matrices()
    else:
        basis = ReducedBasis.of_beam(vehicle.mesh, Properties.of_mesh(vehicle.mesh), modes)
        matrices = batch.system.project(basis.Phi)
    values = eigenvalues(matrices).numpy()[0]
    return values[rigid_mask(values, vehicle.mesh.n_rigid)]


def pitch_inertia(vehicle: Vehicle) -> float:
    """``J_cg = ∫ rhoA (x - x_cg)^2 dx + ∫ rhoI dx`` at lift-off (kg m^2), exact for
    element-wise constant properties, plus the point masses' ``m (x - x_cg)^2 + J``.
    """
    x, rhoA = vehicle.mesh.x_nodes, vehicle.rhoA0
    a, b = x[:-1] - vehicle.center_of_mass, x[1:] - vehicle.center_of_mass
    nodes, mass, inertia = vehicle.mesh.point_nodes
    return float(np.sum(rhoA * (b**3 - a**3) / 3)
                 + np.sum(rhoA * vehicle.I2_over_A * vehicle.mesh.lengths)
                 + np.sum(mass * (x[nodes] - vehicle.center_of_mass) ** 2 + inertia))


def rigid_pitch_limit(vehicle: Vehicle) -> float:
    """The paper's rigid pitch frequency in the rigid-body limit (rad/s)."""
    couple = vehicle.chamber_pressure * vehicle.port_area * (vehicle.mesh.length
                                                             - vehicle.motor_front)
    return float(np.sqrt(couple / pitch_inertia(vehicle)))


def rigid_body() -> list[Result]:
    refs = references()
    vehicle = default_vehicle()
    consistent = rigid_eigenvalues(vehicle.with_model("consistent-loads"),
                                   modes=refs["rigid_consistent"]["modes"])
    paper = vehicle.with_model("paper")
    limit = refs["rigid_limit"]
    return [
        bound("rigid body at lift-off, consistent loads: largest modulus (24 modes)",
              refs["rigid_consistent"]["bound"], float(np.abs(consistent).max())),
        _result("rigid pitch at lift-off, paper loads (rad/s)",
                refs["rigid_paper"]["value"], float(np.abs(rigid_eigenvalues(paper).imag).max()),
                refs["rigid_paper"]["tolerance"]),
        _result("rigid pitch, paper loads, EI x 1000 (rigid-body limit)",
                rigid_pitch_limit(paper),
                float(np.abs(rigid_eigenvalues(paper, limit["stiffness_scale"]).imag).max()),
                limit["tolerance"]),
    ]


def run_all() -> list[Result]:
    """The FE core's validation cases (:func:`fem.validation.run_all`), then the
    vehicle's.
    """
    from fem import validation

    return [*validation.run_all(), *rigid_body()]
