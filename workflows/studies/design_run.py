"""Running a design study (``lvstab design STUDY.yaml --out DIR``, docs/design.md): the
samples' plant frozen once, optuna's TPE over the design variables (its trials in
``DIR/study.db``: a study interrupted is resumed), the best and the starting design
confirmed on fresh samples, slices of the probability along each variable, the best
written as a vehicle file (``DIR/design.yaml``) and everything as ``DIR/result.json``.

Why optuna: the objective is a probability estimated on samples, piecewise constant in
the design (a sample passes or fails) and free of gradients; TPE needs neither, takes
continuous and categorical (structural) variables in one space with conditional ones,
and its storage makes a study resumable and shareable between processes.
"""

from pathlib import Path

import numpy as np

from lvstab.errors import InputError
from lvstab.storage import write_json
from workflows.studies.design import Study, clopper, counted_events, designed_spec
from workflows.studies.design_plants import freeze
from workflows.studies.design_scoring import (
    Prepared,
    _design,
    _filter_numbers,
    _log,
    _plant_values,
    _times,
    evaluate,
    prepare,
)
from workflows.studies.design_spec import Choice
from workflows.studies.design_trials import completed, open_study, run_here, run_on

SLICE_POINTS = 9  # points of each variable's slice across its bounds


def run_study(study: Study, out: str | Path, *, trials: int | None = None,
              progress: bool = True, prepared: Prepared | None = None,
              client=None) -> dict:
    """Run (or resume) the study in ``out``, its trials here or on the dask cluster of
    ``client``; the result (also ``out/result.json``)."""
    out = Path(out)
    block = study.block
    trials = block.trials if trials is None else trials
    prepared = prepare(study, progress) if prepared is None else prepared
    vehicle, plants, numbers, start = (prepared.vehicle, prepared.plants, prepared.numbers,
                                       prepared.start)
    out.mkdir(parents=True, exist_ok=True)
    storage = block.storage or f"sqlite:///{(out / 'study.db').resolve()}"
    constrained = block.nominal_margins
    opt = open_study(storage, block.seed)
    if not opt.trials:
        first = _start_trial(block, numbers)
        if first is not None:
            opt.enqueue_trial(first)
    done = completed(opt)
    left = max(0, trials - len(done))
    where = "here" if client is None else "on the dask cluster"
    _log(progress, f"lvstab design: {len(done)} trials done, {left} to run {where} "
         f"(optuna TPE, {storage})")
    if left and client is None:
        run_here(study, prepared, opt, left, progress)
    elif left:
        run_on(client, study, storage, trials, left, progress)
        opt = open_study(storage, block.seed)
    complete = completed(opt)
    best, feasible = _best(complete, constrained)
    values, control, filters = _design(study, vehicle, best.params)
    plant_values = _plant_values(study, best.params)
    trained = evaluate(study, plants(plant_values), values, control)
    slices = _slices(study, plants, vehicle, best.params)
    seed = (study.config.design.seed + 1 if block.confirm_seed is None else block.confirm_seed)
    _log(progress, f"lvstab design: confirming the start and the best on "
         f"{block.confirm_samples} fresh samples (seed {seed})")
    _, fresh = freeze(study, samples=block.confirm_samples, seed=seed, nominal=False)
    start_fresh = clopper(evaluate(study, fresh, {}, None))
    if plant_values:  # the best's own plant on the fresh samples
        fresh = freeze(study, plant_values, block.confirm_samples, seed, nominal=False)[1]
    confirm = {"start": start_fresh,
               "best": clopper(evaluate(study, fresh, values, control))}
    spec = designed_spec(study.vehicle, {**values, **plant_values}, filters,
                         _filter_numbers(best.params))
    _write_yaml(out / "design.yaml", spec)
    history = [{"trial": t.number, "value": t.value, "p_pass": t.user_attrs.get("p_pass"),
                "quantile": t.user_attrs.get("quantile"),
                "constraint": t.user_attrs.get("constraint"), "params": t.params}
               for t in complete]
    counted = counted_events({**start["events"], "any": None}, block)
    result = {
        "vehicle": spec["name"], "objective": block.objective, "trials": len(history),
        "samples": study.config.design.samples,
        "flight_states": int(plants({}).margins.size[1]),
        "requirements": counted,
        "variables": {p: {"low": b.low, "high": b.high, "start": numbers[p],
                          "best": float(best.params[p]),
                          **({"choices": b.choices} if isinstance(b, Choice) else {})}
                      for p, b in block.variables.items()},
        "filters": best.params.get("filters"),
        "start": {"scoring": clopper(start), "fresh": confirm["start"],
                  **_nominal_of(start)},
        "best": {"scoring": clopper(trained), "fresh": confirm["best"],
                 "params": best.params, **_nominal_of(trained)},
        "overstated_by": trained["p_pass"] - confirm["best"]["p_pass"],
        "confirm": {"samples": block.confirm_samples, "seed": seed},
        "slices": slices, "history": history,
        "design_file": str(out / "design.yaml"),
    }
    if constrained:
        result["nominal_margins"] = {"feasible": feasible, "trials_feasible": sum(
            1 for t in complete if t.user_attrs.get("constraint", 1.0) <= 0)}
    if block.steps is not None:
        result["steps"] = _step_curves(study, prepared, values, control, plant_values)
    write_json(out / "result.json", result)
    return result


def _nominal_of(s: dict) -> dict:
    return {"nominal": s["nominal"]} if "nominal" in s else {}


def _start_trial(block, numbers: dict) -> dict | None:
    """The starting design as the first trial, where it lies in the design space."""
    def inside(p: str, v) -> bool:
        b = block.variables[p]
        if isinstance(b, Choice):
            return any(abs(v - c) <= 1e-12 * max(1.0, abs(c)) for c in b.choices)
        return b.low <= v <= b.high

    first = {p: (min(block.variables[p].choices, key=lambda c: abs(c - v))
                 if isinstance(block.variables[p], Choice) else v)
             for p, v in numbers.items() if v is not None and inside(p, v)}
    if len(first) != len(block.variables):
        return None
    if block.filters:
        if "none" not in block.filters:
            return None
        first["filters"] = "none"
    return first


def _best(complete: list, constrained: bool):
    """The best trial (the constrained study's among those that meet the nominal
    margins, where any does) and whether it meets them."""
    if not constrained:
        return max(complete, key=lambda t: t.value), None
    ok = [t for t in complete if t.user_attrs.get("constraint", 1.0) <= 0]
    if ok:
        return max(ok, key=lambda t: t.value), True
    return min(complete, key=lambda t: (t.user_attrs.get("constraint", 1.0), -t.value)), False


def _step_curves(study: Study, prepared: Prepared, values: dict, control,
                 plant_values: dict) -> dict:
    """The step responses the report draws: the first scoring sample's (or the nominal
    vehicle's) at each named state, start and best, with each design's rise times and
    overshoots over the samples (their medians and worst)."""
    t = _times(study.block)
    out = {"t": t[::max(1, t.size // 400)].tolist(), "at": study.block.steps.at,
           "axis": prepared.plants({}).margins.axis}
    for name, plant_set, v, c in (("start", prepared.plants({}), {}, None),
                                  ("best", prepared.plants(plant_values), values, control)):
        every = plant_set.steps.steps(t, v, c)
        r = every if plant_set.nominal_steps is None else plant_set.nominal_steps.steps(t, v, c)
        k = len(study.block.steps.at)
        out[name] = {"y": r["y"][:k, ::max(1, t.size // 400)].tolist(),
                     "rise_time": r["rise_time"][:k].tolist(),
                     "overshoot": r["overshoot"][:k].tolist(),
                     "rise_time_worst": float(np.max(every["rise_time"])),
                     "overshoot_worst": float(np.max(every["overshoot"]))}
    out["shown"] = "nominal" if prepared.plants({}).nominal_steps is not None else "sample 0"
    return out


def _slices(study: Study, plants, vehicle, best: dict) -> dict:
    """``p_pass`` on the scoring samples along each variable across its bounds, the
    others at the best."""
    out = {}
    for path, b in study.block.variables.items():
        grid = (np.asarray(b.choices) if isinstance(b, Choice) else
                np.geomspace(b.low, b.high, SLICE_POINTS) if b.log
                else np.linspace(b.low, b.high, SLICE_POINTS))
        p = []
        for x in grid:
            at = {**best, path: float(x)}
            values, control, _ = _design(study, vehicle, at)
            p.append(evaluate(study, plants(_plant_values(study, at)), values,
                              control)["p_pass"])
        out[path] = {"values": [float(x) for x in grid], "p_pass": p}
    return out


def _write_yaml(path: Path, data: dict) -> None:
    """``data`` as a YAML vehicle file, written atomically."""
    import yaml

    from lvstab.storage import atomic_path

    with atomic_path(path) as tmp:
        Path(tmp).write_text("# lvstab design: the best design of the study (docs/design.md)\n"
                             + yaml.safe_dump(data, sort_keys=False))


def check_out(out: str | Path, study_path: str | Path) -> None:
    """Refuse an ``--out`` that holds another study's trials (results never mixed)."""
    out = Path(out)
    record = out / "study.yaml"
    text = Path(study_path).read_text()
    if record.exists() and record.read_text() != text:
        raise InputError(f"--out {out}: holds another study's trials ({record} differs from "
                         f"{study_path}); give another directory")
    if out.exists() and not record.exists() and any(out.iterdir()):
        raise InputError(f"--out {out}: not empty and not a design study's directory")


def record_study(out: str | Path, study_path: str | Path) -> None:
    """The study file kept beside its trials (what ``check_out`` compares)."""
    from lvstab.storage import atomic_path

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    with atomic_path(out / "study.yaml") as tmp:
        Path(tmp).write_text(Path(study_path).read_text())
