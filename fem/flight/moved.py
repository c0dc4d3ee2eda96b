"""The module paths of ``fem.flight`` before it was arranged in rooms, kept for one
version: ``import fem.flight.onset`` (and every other old path) gives the module's new
home (:data:`MOVED`) with a ``DeprecationWarning`` naming it, attributed to the
importing line. Installed by :mod:`fem.flight` itself; nothing of lvstab imports an old
path."""

import importlib
import importlib.abc
import importlib.util
import sys
import warnings

ROOMS = {
    "definition": ("spec", "vehicle", "propulsion", "aerodynamics", "atmosphere", "slosh",
                   "tanks", "model_form", "control_paths"),
    "ascent": ("trajectory", "states", "parameters", "coefficients", "variants", "reduced"),
    "loop": ("control", "margins", "locus", "responses"),
    "search": ("solver", "march", "bisection", "branch_onsets", "beyond_end", "onset",
               "gradient"),
    "studies": ("sweep", "paper", "checks", "margin_studies", "modal_survey"),
}
MOVED = {f"fem.flight.{name}": f"fem.flight.{room}.{name}"
         for room, names in ROOMS.items() for name in names}


class _OldPath(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Finds an old path and loads it as its new module (the same object)."""

    def find_spec(self, name, path=None, target=None):
        return importlib.util.spec_from_loader(name, self) if name in MOVED else None

    def create_module(self, spec):
        warnings.warn(f"{spec.name} is deprecated: import {MOVED[spec.name]}",
                      DeprecationWarning, stacklevel=2)
        return importlib.import_module(MOVED[spec.name])

    def exec_module(self, module) -> None:
        """Nothing to run: the new module is loaded already."""


def install() -> None:
    """Put the finder first on ``sys.meta_path`` (once)."""
    if not any(isinstance(f, _OldPath) for f in sys.meta_path):
        sys.meta_path.insert(0, _OldPath())
