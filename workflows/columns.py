"""The columns of a campaign's result parts (docs/campaign-format.md)."""

from fem.flight.parameters import NAMES

RESULT_COLUMNS = ("sample", *NAMES, "onset_mach", "onset_type", "censored", "at_start",
                  "branch", "frequency", "end_mach", "rigid_mach", "rigid_type", "status",
                  "message")
