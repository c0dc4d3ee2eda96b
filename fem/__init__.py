"""lvstab's deterministic model: the beam finite element core and the vehicle in flight.

The launch vehicle's physics lives in :mod:`fem.flight`.

The entry points most users need::

    from fem import default_vehicle, onset_mach, Parameters
    onset = onset_mach(default_vehicle(), Parameters(stiffness_scale=[0.95, 1.0, 1.05]))

They are imported on first use, so that importing a light module of the package (a
schema, the parameter names) does not import PyTorch.
"""

from importlib import import_module

_EXPORTS = {
    "Case": "fem.case", "Loads": "fem.assembly", "Matrices": "fem.assembly",
    "Properties": "fem.assembly", "assemble": "fem.assembly", "element_system": "fem.assembly",
    "ReducedBasis": "fem.eigen", "eigenvalues": "fem.eigen", "Mesh": "fem.mesh",
    "Segment": "fem.mesh", "Onset": "fem.flight.onset", "onset_mach": "fem.flight.onset",
    "Parameters": "fem.flight.parameters", "Vehicle": "fem.flight.vehicle",
    "default_vehicle": "fem.flight.vehicle", "load_vehicle": "fem.flight.vehicle",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> object:
    if name in _EXPORTS:
        return getattr(import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'fem' has no attribute {name!r}")
