"""The launch vehicle in flight, in rooms by what a reader comes to change, each
importing only the rooms below it (bottom up; docs/architecture.md):

* :mod:`fem.flight.definition`: the vehicle described (its file, mesh and masses,
  motor, aerodynamics, atmosphere, tanks and slosh, model form);
* :mod:`fem.flight.ascent`: its flight (trajectories, flight states, parameters, the
  coefficient table, sample-by-sample variants, the reduced route);
* :mod:`fem.flight.loop`: the attitude loop at flight states (the control block, its
  margins, the root locus, responses);
* :mod:`fem.flight.search`: the onset search (the batched eigen-solver, the march,
  bisection, branch onsets, gradients: :func:`onset_mach`);
* :mod:`fem.flight.transient`: the vehicle in time (the time-varying loop along the
  trajectory integrated: initial conditions, commands, gusts);
* :mod:`fem.flight.studies`: studies of one vehicle (sweeps, the paper's comparison,
  margins along the trajectory, the modal survey);
* :mod:`fem.flight.databook`: a vehicle from its flight-control data book.

Built on the finite element core (:mod:`fem`), which knows nothing of it. The entry
points most users need::

    from fem.flight import default_vehicle, onset_mach, Parameters
    onset = onset_mach(default_vehicle(), Parameters(stiffness_scale=[0.95, 1.0, 1.05]))

They are imported on first use, so that importing a light module of the package (a
schema, the parameter names) does not import PyTorch. The modules' paths before the
rooms (``fem.flight.onset``, ``fem.flight.margins``, ...) still import, for one
version, with a ``DeprecationWarning`` (:mod:`fem.flight.moved`).
"""

from importlib import import_module

from fem.flight import moved

_EXPORTS = {
    "Onset": "fem.flight.search.onset", "onset_mach": "fem.flight.search.onset",
    "Parameters": "fem.flight.ascent.parameters", "Vehicle": "fem.flight.definition.vehicle",
    "default_vehicle": "fem.flight.definition.vehicle",
    "load_vehicle": "fem.flight.definition.vehicle",
}
__all__ = sorted(_EXPORTS)
moved.install()


def __getattr__(name: str) -> object:
    if name in _EXPORTS:
        return getattr(import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'fem.flight' has no attribute {name!r}")
