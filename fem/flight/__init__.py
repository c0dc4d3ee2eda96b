"""The launch vehicle in flight: its definition (:mod:`fem.flight.spec`) and numerical
model (:mod:`fem.flight.vehicle`), standard atmosphere, aerodynamics, ideal nozzle,
trajectories, flight states as assembler input (:mod:`fem.flight.states`), the model
form (:mod:`fem.flight.model_form`), the batched onset kernel (:mod:`fem.flight.onset`)
and the analyses of one vehicle (:mod:`fem.flight.sweep`). Built on the finite element
core (:mod:`fem`), which knows nothing of it.

The entry points most users need::

    from fem.flight import default_vehicle, onset_mach, Parameters
    onset = onset_mach(default_vehicle(), Parameters(stiffness_scale=[0.95, 1.0, 1.05]))

They are imported on first use, so that importing a light module of the package (a
schema, the parameter names) does not import PyTorch.
"""

from importlib import import_module

_EXPORTS = {
    "Onset": "fem.flight.onset", "onset_mach": "fem.flight.onset",
    "Parameters": "fem.flight.parameters", "Vehicle": "fem.flight.vehicle",
    "default_vehicle": "fem.flight.vehicle", "load_vehicle": "fem.flight.vehicle",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> object:
    if name in _EXPORTS:
        return getattr(import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'fem.flight' has no attribute {name!r}")
