"""lvstab: probabilistic stability analysis of slender, flexible launch vehicles.

The package's modules (``lvstab.errors``, ``lvstab.schema``, ``lvstab.storage``) are
the bottom layer every other package builds on. The package itself is also the
public front door for scripts: ``lvstab.evaluate(inputs, vehicle=..., outputs=[...])``
(:func:`workflows.campaigns.api.evaluate`), loaded on first use, so that importing
``lvstab.errors`` loads nothing above it.
"""

from importlib import import_module

__all__ = ["evaluate"]

_EXPORTS = {"evaluate": "workflows.campaigns.api"}  # name -> the module that defines it


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'lvstab' has no attribute {name!r}")
