"""lvstab's deterministic model: the beam finite element core.

Elements, meshes, assembly, the eigen solution and the stability checks; it knows
nothing of the vehicle in flight, which lives in :mod:`fem.flight` and builds on it.

The core's entry points::

    from fem import Mesh, Properties, assemble, eigenvalues

They are imported on first use, so that importing a light module of the package does
not import PyTorch.
"""

from importlib import import_module

_EXPORTS = {
    "Case": "fem.case", "Loads": "fem.assembly", "Matrices": "fem.assembly",
    "Properties": "fem.assembly", "assemble": "fem.assembly", "element_system": "fem.assembly",
    "ReducedBasis": "fem.eigen", "eigenvalues": "fem.eigen", "Mesh": "fem.mesh",
    "Segment": "fem.mesh",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> object:
    if name in _EXPORTS:
        return getattr(import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'fem' has no attribute {name!r}")
