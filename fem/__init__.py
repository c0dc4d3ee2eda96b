"""lvstab's deterministic model: elements, assembly, loads, vehicle, eigen-solution, stability.

The entry points most users need::

    from fem import default_vehicle, onset_mach, Parameters
    onset = onset_mach(default_vehicle(), Parameters(stiffness_scale=[0.95, 1.0, 1.05]))
"""

from fem.assembly import Loads, Matrices, Properties, assemble, element_system
from fem.case import Case
from fem.eigen import ReducedBasis, eigenvalues
from fem.errors import InputError, LvstabError, NumericalError, StorageError
from fem.mesh import Mesh, Segment
from fem.onset import Onset, onset_mach
from fem.parameters import Parameters
from fem.vehicle import Vehicle, default_vehicle, load_vehicle

__all__ = [
           "Case",
           "InputError",
           "Loads",
           "LvstabError",
           "Matrices",
           "Mesh",
           "NumericalError",
           "Onset",
           "Parameters",
           "Properties",
           "ReducedBasis",
           "Segment",
           "StorageError",
           "Vehicle",
           "assemble",
           "default_vehicle",
           "eigenvalues",
           "element_system",
           "load_vehicle",
           "onset_mach",
]
