"""What one chunk's evaluation needs beside its vehicle and samples (:class:`TaskSettings`).

It travels with every task of a campaign to a dask worker, so it is plain data: the
campaign file's ``solver`` block, the model form, the test article, the vehicle
variants, and what a study asks of the task beyond a campaign's columns. Nothing here
imports the numerics: the CLI builds it while parsing.
"""

from dataclasses import dataclass, replace


@dataclass(frozen=True)
class TaskSettings:
    """The settings of :func:`workflows.campaigns.evaluate.evaluate_chunk`.

    ``method``, ``modes``: the onset kernel's route and stationary modes; ``chunk``:
    samples per task; ``gradients``: also ``dM*/dtheta``; ``margin_points``: a
    controlled vehicle's flight states for its margins; ``branches``: also bending
    modes ``1..branches``' own onsets (the campaign file's ``solver`` block, those six).
    ``model``: a model form replacing the vehicle file's own (a preset's name or its
    dumped form; ``None``: the file's); ``test_article``: the test article whose
    frequencies each sample records (dumped, or ``None``); ``variants``: the campaign's
    vehicle paths and stiffness field (``paths``, ``scaled``, ``field``; ``None``
    without extra inputs). ``beyond``: a
    censored onset continued past the sweep's end (the rare-event studies); ``margins``:
    a controlled vehicle's margins computed (off for a study of the onset alone);
    ``time_domain``: each sample of a controlled vehicle also flown in time
    (:data:`workflows.campaigns.columns.TIME_COLUMNS`).
    """

    method: str = "reduced"
    modes: int = 16
    chunk: int = 16
    gradients: bool = False
    margin_points: int = 30
    branches: int = 0
    model: dict | str | None = None
    test_article: dict | None = None
    variants: dict | None = None
    beyond: bool = False
    margins: bool = True
    time_domain: bool = False

    def but(self, **changes: object) -> "TaskSettings":
        """These settings with ``changes``."""
        return replace(self, **changes)
