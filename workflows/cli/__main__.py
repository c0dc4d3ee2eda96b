"""``python -m workflows.cli``: the ``lvstab`` command."""

import sys

from workflows.cli import main

sys.exit(main())
