"""Deprecated path, kept for one version: use :mod:`workflows.campaigns.api`.

``workflows.api`` moved when ``workflows/`` was arranged in rooms by job
(docs/architecture.md); this module re-exports the new one's public names.
"""

import warnings

from workflows.campaigns.api import *  # noqa: F403

warnings.warn("workflows.api is deprecated: import workflows.campaigns.api",
              DeprecationWarning, stacklevel=2)
