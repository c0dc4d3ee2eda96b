"""The frozen plants a design study scores its designs on (docs/design.md).

A design is scored on the study's samples at the margins' flight states
(:class:`fem.flight.studies.loop_design.FrozenPlant`), at the named states of its
step-response requirements when it has them, and, with ``nominal_margins``, on the
vehicle file's own inputs (the nominal vehicle) at both: a :class:`PlantSet`. Design
variables of the plant (a station, a tank's damping) need a set of their own
(:class:`Plants` keeps the last few).
"""

import threading
from dataclasses import dataclass

import numpy as np
import pandas as pd

from workflows.studies.design import Study


@dataclass
class PlantSet:
    """The plants of one set of plant values: ``margins`` (the samples at the margins'
    states), ``steps`` (the samples at the step requirements' states, or None), and the
    nominal vehicle's ``nominal`` and ``nominal_steps`` (None without ``nominal_margins``)."""

    margins: object
    steps: object = None
    nominal: object = None
    nominal_steps: object = None


def freeze(study: Study, values: dict | None = None, samples: int | None = None,
           seed: int | None = None, nominal: bool | None = None):
    """The study's vehicle and its :class:`PlantSet` with the plant's design ``values``
    written in: on the scoring samples, or ``samples`` fresh ones drawn with ``seed``
    (and the nominal vehicle's plants when ``nominal``, default the study's
    ``nominal_margins``)."""
    block = study.block
    nominal = block.nominal_margins if nominal is None else nominal
    frame = _frame(study, samples, seed)
    at = None if block.steps is None else np.asarray(block.steps.at, dtype=float)
    vehicle, plant = _plant(study, frame, values)
    plants = PlantSet(plant)
    if at is not None:
        plants.steps = _plant(study, frame, values, at)[1]
    if nominal:
        plants.nominal = _plant(study, None, values)[1]
        if at is not None:
            plants.nominal_steps = _plant(study, None, values, at)[1]
    return vehicle, plants


def _frame(study: Study, samples: int | None, seed: int | None) -> pd.DataFrame:
    from workflows.campaigns.lifecycle import draw_samples

    config = study.config
    if samples is not None:
        config = config.model_copy(update={"design": config.design.model_copy(
            update={"samples": samples, "seed": seed})})
    return draw_samples(config, study.base)


def _plant(study: Study, frame: pd.DataFrame | None, values: dict | None,
           at: np.ndarray | None = None):
    """The study's vehicle and the frozen plant of the samples of ``frame`` (None: the
    nominal vehicle, one sample) at the margins' states or at ``at``."""
    from fem.flight.ascent.parameters import Parameters
    from fem.flight.ascent.variants import with_values
    from fem.flight.definition.spec import VehicleSpec
    from fem.flight.definition.vehicle import Vehicle
    from fem.flight.studies.loop_design import FrozenPlant
    from workflows.campaigns.evaluate import chunk_parameters

    config = study.config
    if study.vehicle.get("kind") == "databook":
        return _books(study, frame, at)
    vehicle = with_values(Vehicle(VehicleSpec.model_validate(study.vehicle)), values or {})
    vehicle = vehicle.with_model(None if config.model is None else config.model.model_dump())
    settings, mach = config.task_settings()
    params = Parameters() if frame is None else chunk_parameters(vehicle, settings, frame)[0]
    plant = FrozenPlant.of_vehicle(vehicle, params, mach_min=mach["min"],
                                   mach_max=mach["max"], points=study.points,
                                   method=settings.method, k=settings.modes, at=at)
    return vehicle, plant


def _books(study: Study, frame: pd.DataFrame | None, at: np.ndarray | None):
    """A data-book study's vehicle (its spec as the law's holder) and the plant of its
    samples: one book per sample with the sample's numbers (a campaign's); the book as
    written for ``frame`` None."""
    from fem.flight.databook.plant import DataBook, set_values
    from fem.flight.databook.spec import databook_spec
    from fem.flight.studies.loop_design import FrozenPlant

    books = []
    rows = [{}] if frame is None else [{n: float(sample[n]) for n in study.config.names}
                                       for _, sample in frame.iterrows()]
    for values in rows:
        control = {k: v for k, v in values.items() if k.startswith("control/")}
        data = set_values(study.vehicle, {k: v for k, v in values.items() if k not in control})
        books.append(DataBook(databook_spec(data), control))
    return books[0], FrozenPlant.of_books(books, at)


class Plants:
    """The plant sets of a study's designs: the vehicle's own, and one per set of plant
    values a design asks for (the last few kept; designs scored at once on threads share
    them under a lock)."""

    def __init__(self, study: Study, plants: PlantSet):
        self.study, self.sets, self.lock = study, {(): plants}, threading.Lock()

    def __call__(self, values: dict) -> PlantSet:
        key = tuple(sorted(values.items()))
        with self.lock:
            if key not in self.sets:
                if len(self.sets) > 4:  # memory: a plant holds its modal sums
                    self.sets.pop(next(k for k in self.sets if k))
                self.sets[key] = freeze(self.study, values)[1]
            return self.sets[key]
