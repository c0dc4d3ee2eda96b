"""Scoring one design of a study (docs/design.md): a trial's parameters as the law's
values, its control block and its added filters; its score on a set of frozen plants
(:func:`evaluate`: the margins, the step responses, the nominal constraint); the
optimiser's value; the study prepared (its plants frozen, its start scored) before
anything is written.
"""

import sys
from dataclasses import dataclass

import numpy as np

from workflows.studies.design import Study, _filters_of, score
from workflows.studies.design_plants import Plants, freeze
from workflows.studies.design_spec import Choice


def _design(study: Study, vehicle, params: dict) -> tuple[dict, object, list | None]:
    """A trial's parameters as the law's values, its control block and its added filters
    (its plant's values: :func:`_plant_values`)."""
    from fem.flight.studies.loop_design import is_law_path

    block = study.block
    values = {p: params[p] for p in block.variables if is_law_path(p)}
    choice = params.get("filters")
    filters = None if choice is None else block.filters[choice]
    control = vehicle.spec.control
    if filters:
        added = _filters_of(vehicle.spec, filters, _filter_numbers(params))
        control = control.model_copy(update={"filters": added})
    return values, control, filters


def _filter_numbers(params: dict) -> dict:
    """A trial's numbers of the filters its choice adds, by ``filters.<i>.<key>``
    (the trial names them ``filters.<choice>.<i>.<key>``)."""
    prefix = f"filters.{params.get('filters')}."
    return {"filters." + k.removeprefix(prefix): v for k, v in params.items()
            if k.startswith(prefix)}


def _plant_values(study: Study, params: dict) -> dict:
    """A trial's values of the variables that change the plant (not the law's)."""
    from fem.flight.studies.loop_design import is_law_path

    return {p: float(params[p]) for p in study.block.variables if not is_law_path(p)}


def evaluate(study: Study, plants, values: dict, control) -> dict:
    """A design's score on a :class:`PlantSet` (:func:`score`: its margins and, with
    step requirements, its step responses), with ``constraint`` (with
    ``nominal_margins``: 0 where the nominal vehicle meets every counted requirement,
    else how far its worst normalised margin lies below one, at least 1e-6; the
    constrained TPE's, <= 0 feasible)."""
    block = study.block
    t = _times(block)
    steps = None if plants.steps is None else plants.steps.steps(t, values, control)
    s = score(plants.margins.margins(values, control), block, steps)
    if plants.nominal is not None:
        steps = (None if plants.nominal_steps is None else
                 plants.nominal_steps.steps(t, values, control))
        n = score(plants.nominal.margins(values, control), block, steps)
        s["nominal"] = {"passes": bool(n["passes"]), "quantile": n["quantile"],
                        "events": n["events"]}
        s["constraint"] = 0.0 if n["passes"] else max(1.0 - n["quantile"], 1e-6)
    return s


def _times(block) -> np.ndarray | None:
    if block.steps is None:
        return None
    return np.arange(round(block.steps.duration / block.steps.dt) + 1) * block.steps.dt


def _objective_value(s: dict, study: Study) -> float:
    """What the optimiser maximises: ``p_pass``, ties broken by the worst normalised
    margin's quantile at a weight below one sample's share (``tanh(q) / (2 n)``, so that
    it never reorders two different probabilities); or that quantile itself."""
    if study.block.objective == "quantile":
        return s["quantile"]
    return s["p_pass"] + np.tanh(s["quantile"]) / (2 * s["n"])


@dataclass
class Prepared:
    """A study ready to run: its vehicle, the plant sets of its designs (``plants``),
    the starting design's numbers and score (every check of the study's requirements
    done: nothing is written before)."""

    vehicle: object
    plants: Plants
    numbers: dict
    start: dict


def prepare(study: Study, progress: bool = True) -> Prepared:
    """Freeze the scoring samples' plants and score the starting design (one-line
    errors: a requirement the vehicle does not have, a named state past burnout)."""
    _log(progress, f"lvstab design: freezing the plant of {study.config.design.samples} "
         "samples")
    vehicle, first = freeze(study)
    plants = Plants(study, first)
    numbers = {p: _start_value(study, first.margins, p) for p in study.block.variables}
    start = evaluate(study, first, {}, None)
    return Prepared(vehicle, plants, numbers, start)


def _log(progress: bool, text: str) -> None:
    if progress:
        print(text, file=sys.stderr, flush=True)


def _suggest(trial, block) -> dict:
    """A trial's parameters: each variable (a float in its bounds, or one of its
    choices), the filters' choice and the numbers of the filters it adds."""
    params = {p: (trial.suggest_categorical(p, b.choices) if isinstance(b, Choice) else
                  trial.suggest_float(p, b.low, b.high, log=b.log))
              for p, b in block.variables.items()}
    if block.filters:
        choice = trial.suggest_categorical("filters", list(block.filters))
        params["filters"] = choice
        for i, f in enumerate(block.filters[choice]):
            for key, v in f.items():
                if isinstance(v, dict):
                    name = f"filters.{choice}.{i}.{key}"
                    params[name] = trial.suggest_float(name, float(v["low"]), float(v["high"]),
                                                       log=bool(v.get("log", False)))
    return params


def _start_value(study: Study, plant, path: str) -> float | None:
    """The starting design's value of a variable: the law's (the first state's), or the
    vehicle file's (a plant number); None for a filter the design adds."""
    from fem.flight.ascent.variants import resolve
    from fem.flight.definition.spec import VehicleSpec
    from fem.flight.studies.loop_design import is_law_path

    if is_law_path(path):
        try:
            return float(plant.numbers(path)[0])
        except KeyError:
            return None
    spec = VehicleSpec.model_validate(study.vehicle)
    value = resolve(spec, path).nominal(spec)[0]
    return None if value is None else float(value)
