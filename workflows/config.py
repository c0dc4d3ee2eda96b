"""Deprecated path, kept for one version: use :mod:`workflows.campaigns.config`.

``workflows.config`` moved when ``workflows/`` was arranged in rooms by job
(docs/architecture.md); this module re-exports the new one's public names.
"""

import warnings

from workflows.campaigns.config import *  # noqa: F403

warnings.warn("workflows.config is deprecated: import workflows.campaigns.config",
              DeprecationWarning, stacklevel=2)
