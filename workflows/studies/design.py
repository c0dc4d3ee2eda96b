"""Design under uncertainty: the loop that meets every requirement at every flight state
with the highest probability over the study's uncertain inputs (``lvstab design``,
docs/design.md).

Every design is scored on the same samples (common random numbers): a control-law
design variable leaves the plant unchanged, so the plant of those samples is frozen
once (:class:`fem.flight.studies.loop_design.FrozenPlant`) and each design closes its
loop on it. The optimiser is optuna's TPE, its trials in an SQLite file in the study's
directory: a study interrupted is resumed, not restarted. The best design and the
starting one are then scored again on fresh samples (another seed), with
Clopper-Pearson intervals, and the best written as a vehicle file.
"""

import copy
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from lvstab.errors import InputError
from uq.estimators import clopper_pearson
from workflows.campaigns.columns import requirement_events
from workflows.campaigns.config import CampaignConfig
from workflows.studies.design_spec import StudyBlock

PHYSICAL = {  # a design variable's physical range, by the path's last key (name: low, high)
    "omega": (0.0, None), "zeta": (0.0, None), "zeta_zero": (0.0, None),
    "zeta_pole": (0.0, None), "tau": (0.0, None), "omega_zero": (0.0, None),
    "omega_pole": (0.0, None), "zeta_c": (0.0, 1.0), "factor": (0.0, None),
    "minimum": (0.0, None), "omega_c": (0.0, None), "delay": (0.0, None),
    "integral": (0.0, None), "gain_scale": (0.0, None), "damping": (0.0, None),
}


@dataclass(frozen=True)
class Study:
    """A study file read and checked: its campaign (``config``, bound to ``vehicle``, a
    spec dict), its ``study`` block and where it was read from (``base``)."""

    config: CampaignConfig
    block: StudyBlock
    vehicle: dict
    base: Path | None

    @property
    def points(self) -> int:
        """Flight states of each sample's trajectory: the study's, else the campaign's
        ``solver.margin_points`` (its margins' states)."""
        return self.block.points or self.config.solver.margin_points


def load_study(path: str | Path) -> Study:
    """A study file (one-line errors naming the field; nothing written)."""
    from lvstab.schema import read_yaml, validate
    from workflows.campaigns.directory import resolve_vehicle

    path = Path(path)
    data = read_yaml(path)
    if not isinstance(data, dict) or not isinstance(data.get("study"), dict):
        raise InputError(f"{path}: a study file is a campaign file with a study block "
                         "(docs/design.md); no study: found")
    block = validate(StudyBlock, data["study"], prefix=f"{path}: study.")
    config = validate(CampaignConfig, {k: v for k, v in data.items() if k != "study"},
                      prefix=f"{path}: ")
    vehicle = resolve_vehicle(config, path.parent)
    config = config.bound(vehicle)
    check_variables(block, vehicle, config)
    return Study(config, block, vehicle, path.parent)


def check_variables(block: StudyBlock, vehicle: dict, config: CampaignConfig) -> None:
    """Each design variable a number of the vehicle's law, or of a segment vehicle's file
    (a station, a tank's damping: the plant), within its physical range and not an
    uncertain input too; each added filter valid with its bounds' middle."""
    from fem.flight.definition.control_paths import block_numbers, control_numbers
    from fem.flight.studies.loop_design import is_law_path

    spec = vehicle_control(vehicle)
    if spec.control is None:
        raise InputError("vehicle: the vehicle file has no control block (docs/control.md)")
    book = vehicle.get("kind") == "databook"
    numbers = block_numbers(spec.control, {}) if book else control_numbers(spec)
    added = _added_numbers(block, spec)
    for path, bound in block.variables.items():
        field = f"study.variables.{path}"
        if path in config.names:
            raise InputError(f"{field}: an uncertain input of the study too; a design "
                             "variable is not drawn")
        if not is_law_path(path) and not book:  # a number of the plant: a vehicle path
            from fem.flight.ascent.variants import resolve

            try:
                resolve(spec, path)
            except InputError as exc:
                raise InputError(f"{field}: {exc}") from None
            _check_range(field, path, bound.low, bound.high, spec.length)
            continue
        if path not in numbers and path not in added:
            near = ", ".join(sorted(p for p in numbers if is_law_path(p))[:8])
            raise InputError(f"{field}: not a number of the vehicle's control law (its "
                             f"law's: {near}, ...)" + (" (a data book's study designs "
                                                       "its law only)" if book else ""))
        _check_range(field, path, bound.low, bound.high)
    for name, filters in (block.filters or {}).items():
        for i, f in enumerate(filters):
            for key, value in f.items():
                if isinstance(value, dict):
                    _check_range(f"study.filters.{name}.{i}.{key}", key,
                                 float(value.get("low", np.nan)),
                                 float(value.get("high", np.nan)))
        _filters_of(spec, filters, None)  # each valid at its bounds' middle


def vehicle_control(vehicle: dict):
    """The study's vehicle as a spec with a ``control`` block: a segment vehicle's
    :class:`VehicleSpec`, or a data book's :class:`DataBookSpec` (SI)."""
    if vehicle.get("kind") == "databook":
        from fem.flight.databook.spec import databook_spec

        return databook_spec(vehicle)
    from fem.flight.definition.spec import VehicleSpec

    return VehicleSpec.model_validate(vehicle)


def _check_range(field: str, path: str, low: float, high: float,
                 length: float | None = None) -> None:
    from fem.flight.definition.control_spec import STATIONS

    if not (np.isfinite(low) and np.isfinite(high) and low < high):
        raise InputError(f"{field}: expected bounds low < high, got {low:g}, {high:g}")
    key = path.rsplit("/", 1)[-1]
    if key in STATIONS and length is not None and (low < 0 or high > length * (1 + 1e-12)):
        raise InputError(f"{field}: bounds {low:g}..{high:g} leave the vehicle (expected "
                         f"stations 0..{length:g} m from the nose)")
    lo, hi = PHYSICAL.get(key, (None, None))
    if (lo is not None and low <= lo and key != "integral") or (
            hi is not None and high > hi):
        allowed = f"> {lo:g}" if hi is None else f"in ({lo:g}, {hi:g}]"
        raise InputError(f"{field}: bounds {low:g}..{high:g} leave the physical range "
                         f"(expected {allowed})")


def _added_numbers(block: StudyBlock, spec) -> set[str]:
    """The paths of the filters a structural choice adds (after the vehicle's own)."""
    first = len(spec.control.filters)
    return {f"control/filters/{first + i}/{key}" for filters in (block.filters or {}).values()
            for i, f in enumerate(filters) for key in f if key != "type"}


def _filters_of(spec, filters: list[dict], params: dict | None) -> list:
    """The control block's filters with ``filters`` added, their bounded numbers from
    ``params`` (by ``filters.<i>.<key>``; their bounds' middle without)."""
    from fem.flight.definition.control_spec import FilterSpec
    from lvstab.schema import validate

    out = list(spec.control.filters)
    for i, f in enumerate(filters):
        numbers = {k: (float(v) if not isinstance(v, dict) else
                       float(params[f"filters.{i}.{k}"]) if params is not None else
                       0.5 * (float(v["low"]) + float(v["high"])))
                   for k, v in f.items() if k != "type"}
        out.append(validate(FilterSpec, {"type": f.get("type"), **numbers},
                            prefix=f"study.filters.{i}: "))
    return out


# -- scoring ------------------------------------------------------------------------------
def score(tm, block: StudyBlock, steps: dict | None = None) -> dict:
    """One design's score on its samples (:class:`TrajectoryMargins` ``tm``; ``steps``
    its step responses at the step requirements' states, :meth:`FrozenPlant.steps`):
    each sample's requirement events (the campaigns' own, :func:`requirement_events`,
    with the closed loop unstable at a state, the rigid crossover below the study's
    floor and the step responses' rise and overshoot as events), ``p_pass`` (no event
    of the counted ones, ``block.require``, at any state), each event's share, and the
    ``quantile`` of each sample's worst normalised margin (margin over requirement;
    1 is on it)."""
    worst = tm.worst()
    has = ~np.isnan(tm.shaped("bending_frequency")).all(axis=(0, 1))  # modes the plant has
    worst = {k: v for k, v in worst.items() if not (
        k.startswith("bending_") and not has[int(k.split("_")[1]) - 1])}
    frame = pd.DataFrame(worst)
    first = {}
    if block.closed_loop_stable:
        first["closed_loop"] = ~tm.closed_loop_stable.all(axis=1)
    if block.crossover_min is not None:
        crossover = tm.shaped("rigid_crossover")
        with np.errstate(invalid="ignore"):
            first["crossover"] = ~(np.nan_to_num(crossover, nan=0.0)
                                   >= block.crossover_min).all(axis=1)
    first.update(step_events(steps, block, len(frame)))
    events = requirement_events(frame, tm.requirements, first)
    counted = counted_events(events, block)
    failed = np.logical_or.reduce([events[k] for k in counted])
    normalised = normalised_worst(worst, tm.requirements)
    return {"p_pass": float(1 - failed.mean()), "passes": int((~failed).sum()),
            "n": int(failed.size),
            "events": {k: float(v.mean()) for k, v in events.items() if k != "any"},
            "quantile": float(np.quantile(normalised, block.quantile)),
            "_pass": ~failed}


def step_events(steps: dict | None, block: StudyBlock, n: int) -> dict:
    """Each of `n` samples' step events: a rise slower or an overshoot larger than the
    study's at any of its named states (``steps``: `n k` rows, sample-major)."""
    if steps is None:
        return {}
    spec, out = block.steps, {}
    if spec.rise_time_max is not None:
        out["step_rise"] = (steps["rise_time"].reshape(n, -1) > spec.rise_time_max).any(1)
    if spec.overshoot_max is not None:
        out["step_overshoot"] = (steps["overshoot"].reshape(n, -1)
                                 > spec.overshoot_max).any(1)
    return out


def counted_events(events: dict, block: StudyBlock) -> list[str]:
    """The events a sample must avoid to pass: ``block.require``'s (each one this
    vehicle and study have: a mode the plant does not have is refused), else all."""
    names = [k for k in events if k != "any"]
    if block.require is None:
        return names
    for name in block.require:
        if name not in names:
            modes = ", ".join(k for k in names if k.startswith(("bending_", "slosh_")))
            what = (f"the vehicle has no mode {name} (its modes: {modes or 'none'})"
                    if name.startswith(("bending_", "slosh_")) else
                    "not a requirement of this study")
            raise InputError(f"study.require: {name}: {what}; expected names of: "
                             f"{', '.join(names)}")
    return list(block.require)


def normalised_worst(worst: dict, r: dict) -> np.ndarray:
    """Each sample's worst margin over its requirement (`n`): the rigid gain margins'
    and phase margin's ratios (no crossover: no limit) and the modes' ratios (no
    crossover: 0)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        ratios = [-worst["rigid_gain_margin_low_db"] / r["rigid_gain_db"],
                  worst["rigid_gain_margin_high_db"] / r["rigid_gain_db"],
                  worst["rigid_phase_margin_deg"] / r["rigid_phase_deg"]]
        ratios = [np.where(np.isfinite(x), x, np.inf) for x in ratios]
        ratios += [np.nan_to_num(v, nan=0.0) for k, v in worst.items()
                   if k.endswith("_margin_ratio")]
    return np.min(np.stack(ratios), axis=0)


def clopper(result: dict) -> dict:
    """``p_pass`` with its 95 % Clopper-Pearson interval."""
    lo, hi = clopper_pearson(result["passes"], result["n"])
    return {"p_pass": result["p_pass"], "ci": [lo, hi], "n": result["n"],
            "p_fail": 1 - result["p_pass"], "p_fail_ci": [1 - hi, 1 - lo],
            "events": result["events"], "quantile": result["quantile"]}


def designed_spec(vehicle: dict, values: dict, filters: list[dict] | None,
                  params: dict | None) -> dict:
    """The vehicle file (a spec dict) of a design: its filters added, its values written."""
    from fem.flight.definition.control_paths import write_value

    data = copy.deepcopy(vehicle)
    if filters:
        spec = vehicle_control(vehicle)
        data["control"]["filters"] = [f.model_dump(mode="json", exclude_none=True)
                                      for f in _filters_of(spec, filters, params)]
    if vehicle.get("kind") == "databook":
        for path, value in values.items():
            write_value(data, path, float(value))
        vehicle_control(data)  # the designed book checked as every command reads it
        return data
    from fem.flight.ascent.variants import with_values
    from fem.flight.definition.vehicle import Vehicle

    designed = with_values(Vehicle(vehicle_control(data)), {p: float(v) for p, v in
                                                            values.items()})
    return designed.spec.model_dump(mode="json")
