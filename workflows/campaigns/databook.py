"""Campaigns on a data-book vehicle (docs/campaign-format.md, "Data-book vehicles"): the
SLS-style frequency-domain Monte Carlo, each sample the book with its uncertain numbers
(a bending frequency, a slope, ``mu_alpha``, a gain: any path of the file, in its units)
drawn, its margins at the book's flight points and its closed-loop onset along the
book's axis.

A book has no Mach sweep of its own and none of the segment model's named parameters,
stiffness field or test article: a sample's result is the closed loop's stability at
every point, the first axis value where it is lost (``onset_axis``, time in s or Mach;
NaN where stable throughout), and each margin's worst value over the points, as a
segment vehicle's campaign records them (:data:`workflows.campaigns.columns.MARGIN_COLUMNS`).
"""

import numpy as np
import pandas as pd

from lvstab.errors import InputError
from workflows.campaigns.columns import (
    MARGIN_COLUMNS,
    book_columns,
    book_slosh,
    requirement_events,
)


def is_book(vehicle: dict) -> bool:
    """Whether a campaign's vehicle (its file as a plain dict) is a data book."""
    return vehicle.get("kind") == "databook"


def check_book_config(config, vehicle: dict) -> None:
    """Refuse what a data book cannot take, and every path it has no number at (the
    book validated with each path at its own value, the file's units)."""
    from fem.flight.databook.plant import DataBook, number_at, set_values
    from fem.flight.databook.spec import databook_spec

    named = [name for name in config.parameters if "/" not in name]
    if named:
        raise InputError(f"parameters: {named[0]}: a data book has none of the segment "
                         "model's named parameters; vary its numbers by path, e.g. "
                         "flight_points/0/modes/0/frequency")
    if config.fields is not None:
        raise InputError("fields: a data book has no mesh for a stiffness field")
    if config.scaled:
        raise InputError(f"parameters.{config.scaled[0]}.scale: give a data book's numbers "
                         "as values (in the file's units)")
    if vehicle.get("control") is None:
        raise InputError("vehicle: the data book has no control block (docs/control.md)")
    paths = [p for p in config.parameters if not p.startswith("control/")]
    data = set_values(vehicle, {p: number_at(vehicle, p, "parameters:") for p in paths})
    book = DataBook(databook_spec(data, "vehicle: "))
    control = {p: 0.0 for p in config.parameters if p.startswith("control/")}
    unknown = [p for p in control if p not in book.nominal]
    if unknown:
        raise InputError(f"parameters: {unknown[0]}: no such control number; the data "
                         f"book's: {', '.join(book.nominal)}")


def evaluate_book_chunk(vehicle: dict, settings, samples: pd.DataFrame) -> pd.DataFrame:
    """One row per sample (:func:`book_columns`): the book with the sample's numbers,
    its margins at its points and its closed-loop onset; a sample whose numbers make no
    valid book (a negative frequency drawn) is ``failed`` with the reason."""
    import torch

    from fem.flight.databook.plant import DataBook, set_values
    from fem.flight.databook.spec import databook_spec
    from fem.flight.databook.studies import book_margins, closed_loop_onset

    torch.set_num_threads(1)
    names = [c for c in samples.columns if c != "sample"]
    slosh = [f"slosh_{k}_margin_ratio" for k in range(1, book_slosh(vehicle) + 1)]
    rows = []
    for _, sample in samples.iterrows():
        values = {n: float(sample[n]) for n in names}
        row = {"sample": int(sample["sample"]), **values, "closed_loop_stable": False,
               "onset_axis": np.nan, **dict.fromkeys([*MARGIN_COLUMNS, *slosh], np.nan),
               "status": "ok", "message": ""}
        try:
            control = {k: v for k, v in values.items() if k.startswith("control/")}
            data = set_values(vehicle, {k: v for k, v in values.items() if k not in control})
            book = DataBook(databook_spec(data), control)
            result = book_margins(book)
            onset = closed_loop_onset(book)
        except (InputError, ValueError) as exc:
            row.update(status="failed", message=str(exc).splitlines()[0])
            rows.append(row)
            continue
        row["closed_loop_stable"] = bool(result.closed_loop_stable[0].all())
        row["onset_axis"] = np.nan if onset["censored"] else float(onset[book.axis])
        for name, values in result.worst().items():
            if name in row and not (name.startswith("bending_")  # modes the book lacks
                                    and int(name.split("_")[1]) > book.n_modes):
                row[name] = float(values[0])
        rows.append(row)
    return pd.DataFrame(rows, columns=book_columns(names, len(slosh)))


def book_events(results: pd.DataFrame, requirements: dict) -> dict[str, np.ndarray]:
    """Per solved sample and failure event (bool arrays): the closed loop unstable at
    some point of the book, each margin below its requirement at some point (a margin
    with no crossover cannot fail; a bending mode the book does not have neither), and
    their union."""
    unstable = ~results["closed_loop_stable"].to_numpy(dtype=bool)
    return requirement_events(results, requirements, {"closed_loop_unstable": unstable})


def book_summary(campaign, results: pd.DataFrame) -> "BookSummary":
    """A data-book campaign's summary: how many runs were solved, each event's
    probability with its Clopper-Pearson interval, and the closed-loop onset's
    statistics over the runs that lose stability."""
    from fem.flight.databook.spec import databook_spec
    from uq.estimators import event_probabilities

    ok = results["status"].eq("ok").to_numpy()
    solved = results[ok]
    spec = databook_spec(campaign.vehicle)
    requirements = spec.control.requirements.model_dump()
    control = {**event_probabilities(book_events(solved, requirements), len(solved)),
               "requirements": requirements, "axis": spec.axis}
    onset = solved["onset_axis"].to_numpy(dtype=float)
    lost = onset[np.isfinite(onset)]
    return BookSummary(int(ok.sum()), int((~ok).sum()), not campaign.missing(),
                       int(campaign.manifest["n_samples"]), control,
                       {"axis": spec.axis, "runs": int(lost.size),
                        "min": float(lost.min()) if lost.size else None,
                        "median": float(np.median(lost)) if lost.size else None})


class BookSummary:
    """:func:`book_summary`'s result (``as_dict``: the JSON of ``campaign summary``)."""

    def __init__(self, n, errors, complete, samples, control, onset):
        self.n, self.errors, self.complete, self.samples = n, errors, complete, samples
        self.control, self.onset = control, onset

    def as_dict(self) -> dict:
        return {"kind": "databook", "n": self.n, "errors": self.errors,
                "complete": self.complete, "samples": self.samples,
                "closed_loop_onset": self.onset, "control": self.control}
