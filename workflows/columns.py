"""The columns of a campaign's result parts (docs/campaign-format.md)."""

from fem.flight.parameters import NAMES

RESULT_COLUMNS = ("sample", *NAMES, "onset_mach", "onset_type", "censored", "at_start",
                  "branch", "frequency", "end_mach", "rigid_mach", "rigid_type", "status",
                  "message")

GRADIENT_COLUMNS = tuple(f"d_onset_d_{name}" for name in NAMES)  # with solver.gradients


def result_columns(gradients: bool = False) -> tuple[str, ...]:
    """The columns of a part: :data:`RESULT_COLUMNS`, then the gradients if computed."""
    return RESULT_COLUMNS + (GRADIENT_COLUMNS if gradients else ())
