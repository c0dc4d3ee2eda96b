"""Deprecated path, kept for one version: use :mod:`workflows.campaigns.lifecycle`.

``workflows.campaign`` moved when ``workflows/`` was arranged in rooms by job
(docs/architecture.md); this module re-exports the new one's public names.
"""

import warnings

from workflows.campaigns.lifecycle import *  # noqa: F403

warnings.warn("workflows.campaign is deprecated: import workflows.campaigns.lifecycle",
              DeprecationWarning, stacklevel=2)
