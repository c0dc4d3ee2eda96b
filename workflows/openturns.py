"""Deprecated path, kept for one version: use :mod:`workflows.interfaces.openturns_adapter`.

``workflows.openturns`` moved when ``workflows/`` was arranged in rooms by job
(docs/architecture.md); this module re-exports the new one's public names.
"""

import warnings

from workflows.interfaces.openturns_adapter import *  # noqa: F403

warnings.warn("workflows.openturns is deprecated: import workflows.interfaces.openturns_adapter",
              DeprecationWarning, stacklevel=2)
