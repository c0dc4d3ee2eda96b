"""The task a worker runs: the onset Mach of one chunk of samples.

Pure function of its inputs (the vehicle's spec, the solver settings and the
chunk's parameter values), so the result of a chunk does not depend on which
worker runs it, when, or how often.
"""

import json

import numpy as np
import pandas as pd

from fem.flight.ascent.parameters import NAMES, Parameters, nominal_values
from fem.flight.ascent.variants import Variants
from fem.flight.definition.vehicle import Vehicle, VehicleSpec
from fem.flight.search.onset import Flights, onset_mach
from workflows.campaigns.columns import (
    MARGIN_COLUMNS,
    beyond_column,
    branch_column,
    gradient_column,
    result_columns,
    slosh_columns,
    tank_slosh,
)
from workflows.campaigns.task import TaskSettings


def evaluate_chunk(vehicle_spec: dict, settings: TaskSettings, mach: dict,
                   samples: pd.DataFrame) -> pd.DataFrame:
    """One row per sample with the columns
    :data:`workflows.campaigns.columns.RESULT_COLUMNS` (and, with ``settings.gradients``,
    the onset's derivatives :data:`GRADIENT_COLUMNS`).

    ``samples`` has the column ``sample`` and one column per uncertain parameter (the
    others stay nominal); ``settings`` (:class:`workflows.campaigns.task.TaskSettings`)
    may name a model form (``model``) that replaces the vehicle's own, and the
    campaign's vehicle paths and stiffness field (``variants``; their columns follow the
    five named parameters in the result). A sample the kernel cannot compute is stored with
    ``status = "failed"`` and its reason (:func:`fem.flight.search.onset.onset_mach` isolates
    it), while the others are computed.
    """
    import torch

    if vehicle_spec.get("kind") == "databook":
        from workflows.campaigns.databook import evaluate_book_chunk

        return evaluate_book_chunk(vehicle_spec, settings, samples)
    torch.set_num_threads(1)
    vehicle = Vehicle(VehicleSpec.model_validate(vehicle_spec)).with_model(settings.model)
    params, extra = chunk_parameters(vehicle, settings, samples)
    gradients, branches, beyond = settings.gradients, settings.branches, settings.beyond
    onset = onset_mach(vehicle, params, mach_min=mach["min"], mach_max=mach["max"],
                       method=settings.method, k=settings.modes, gradient=gradients,
                       branches=branches, beyond=beyond,
                       keep_flights=vehicle.spec.control is not None and settings.margins)
    frame = pd.DataFrame({
        "sample": samples["sample"].to_numpy(), "onset_mach": onset.mach,
        "onset_type": onset.type, "censored": onset.censored,
        "at_start": onset.at_start, "branch": onset.branch, "frequency": onset.frequency,
        "end_mach": onset.end_mach, "rigid_mach": onset.rigid_mach,
        "rigid_type": onset.rigid_type, "status": onset.status.astype(str),
        "message": onset.message.astype(str)})
    columns: dict[str, object] = {}  # the rest, joined to the frame once
    nominal = nominal_values(vehicle.chamber_pressure)
    for name in NAMES:  # every parameter's value, nominal where not sampled
        columns[name] = samples[name].to_numpy() if name in samples else nominal[name]
    for name in extra:
        columns[name] = samples[name].to_numpy(dtype=float)
    if gradients:  # dM*/dtheta (NaN where undefined: censored, at the start, failed)
        for j, name in enumerate(onset.gradient_names):
            columns[gradient_column(name)] = onset.gradient[:, j]
    control = vehicle.spec.control is not None
    slosh = tank_slosh(vehicle_spec)
    if control:
        columns["loop_branch"] = onset.loop_branch.astype(object)
        names = (*MARGIN_COLUMNS, *slosh_columns(slosh))
        if settings.margins:
            worst = margin_minima(vehicle, params, onset.status == "ok", mach, settings, names,
                                  onset.flights)
        else:  # not asked for (a study of the onset alone): not computed
            worst = dict.fromkeys(names, np.full(len(frame), np.nan))
        for name in names:
            columns[name] = worst[name]
        if settings.time_domain:
            columns.update(time_columns(vehicle, params, onset.status == "ok", settings))
    article = settings.test_article
    if article is not None:
        frequencies = test_frequencies(vehicle, params, article)
        for k in range(article["modes"]):
            columns[f"test_frequency_{k + 1}"] = frequencies[:, k]
    for k in range(1, branches + 1):  # each bending branch's own onset
        columns[branch_column(k)] = onset.branch_mach[:, k - 1]
        columns[f"branch_{k}_censored"] = onset.branch_censored[:, k - 1]
        for j, name in enumerate(onset.gradient_names if gradients else ()):
            columns[branch_column(k, name)] = onset.branch_gradient[:, k - 1, j]
    if beyond:  # censored onsets continued past the sweep's end: the onset's, each branch's
        parts = [(None, onset.beyond_mach, onset.beyond_gradient)]
        parts += [(k, onset.branch_beyond[:, k - 1], onset.branch_beyond_gradient[:, k - 1]
                   if gradients else None) for k in range(1, branches + 1)]
        for k, values, slopes in parts:
            columns[beyond_column(branch=k)] = values
            for j, name in enumerate(onset.gradient_names if gradients else ()):
                columns[beyond_column(name, k)] = slopes[:, j]
    frame = pd.concat([frame, pd.DataFrame(columns, index=frame.index)], axis=1)
    return frame[list(result_columns(gradients, extra, control,
                                     0 if article is None else article["modes"], branches,
                                     beyond, slosh, settings.time_domain))]


def time_columns(vehicle: Vehicle, params: Parameters, ok: np.ndarray,
                 settings: TaskSettings) -> dict[str, np.ndarray]:
    """Each solved sample flown in time from lift-off to the chunk's earliest burnout
    after a 1 degree attitude error (:func:`fem.flight.transient.simulate.simulate`,
    the chunk's samples in one batch): :data:`TIME_COLUMNS`, NaN for a failed one."""
    from fem.flight.transient.divergence import divergence
    from fem.flight.transient.simulate import Inputs, simulate

    n = ok.size
    out = {"time_diverged": np.zeros(n, dtype=bool), "time_divergence_mach": np.full(n, np.nan),
           "time_peak_gimbal_deg": np.full(n, np.nan), "time_peak_moment": np.full(n, np.nan)}
    rows = np.flatnonzero(ok)
    if not rows.size:
        return out
    station = 0.5 * float(vehicle.mesh.length)
    r = simulate(vehicle, params.take(rows), inputs=Inputs(attitude=np.radians(1.0),
                                                           mode_amplitude=1e-4),
                 stations=(station,), k=min(settings.modes, 6))
    d = divergence(r.t, r.outputs["gimbal"], 2 * np.pi / vehicle.omega1, mach=r.mach)
    out["time_diverged"][rows] = d["diverged"]
    out["time_divergence_mach"][rows] = d["mach"]
    out["time_peak_gimbal_deg"][rows] = np.degrees(np.abs(r.outputs["gimbal"]).max(axis=1))
    out["time_peak_moment"][rows] = np.abs(r.outputs[f"moment@{station:g}"]).max(axis=1)
    return out


def chunk_parameters(vehicle: Vehicle, settings: TaskSettings, samples: pd.DataFrame
                     ) -> tuple[Parameters, list[str]]:
    """The chunk's :class:`fem.flight.ascent.parameters.Parameters` (the named
    parameters sampled, the rest nominal; the vehicle paths and the stiffness field as
    variants) and the names of the extra inputs' columns."""
    variants, extra = _variants(vehicle, settings.variants, samples)
    return Parameters(**{n: samples[n].to_numpy() for n in NAMES if n in samples},
                      variants=variants), extra


def test_frequencies(vehicle: Vehicle, params: Parameters, article: dict) -> np.ndarray:
    """Each sample's test-article frequencies (Hz, `n x modes`; NaN where its inputs
    make no vehicle): the article of ``article`` (a campaign's ``test_article``)."""
    from fem.flight.ascent.variants import build_fleet
    from fem.flight.studies.modal_survey import Article, fleet_frequencies
    from workflows.campaigns.config import TestArticleRecord
    from workflows.campaigns.modal_test import propellant_load, suspension_of

    record = TestArticleRecord.model_validate(article)
    load = propellant_load(record.propellant)
    p, bad = params.screened(vehicle.chamber_pressure)  # a bad sample: NaN, not a failure
    fleet, messages = build_fleet(vehicle, p.variants, p.size)
    key = json.dumps([vehicle.spec.model_dump(mode="json"), load, article], sort_keys=True)
    if key not in _ARTICLES:  # the factor and whitened elements once per worker and article
        _ARTICLES.clear()
        _ARTICLES[key] = Article.of(vehicle, load, suspension_of(record.boundary))
    out = fleet_frequencies(_ARTICLES[key], fleet, p.stiffness_scale, record.modes)
    out[(messages != "") | (bad != "")] = np.nan
    return out


test_frequencies.__test__ = False  # not a pytest function
_ARTICLES: dict = {}  # the last test article a worker built, by its vehicle and settings


def margin_minima(vehicle: Vehicle, params: Parameters, ok: np.ndarray, mach: dict,
                  settings: TaskSettings, names: tuple[str, ...] = MARGIN_COLUMNS,
                  flights: Flights | None = None) -> dict[str, np.ndarray]:
    """Each sample's worst margins along its trajectory (``settings.margin_points``
    flight states, default 30): the columns ``names`` (:data:`MARGIN_COLUMNS` and the
    tanks' slosh ratios), NaN for a failed sample or a margin with no crossover
    anywhere (a slosh mode the margins did not find: NaN too). ``flights``: what the
    onset search of these samples built (:attr:`fem.flight.search.onset.Onset.flights`): its
    closed-loop kernel, where it is of ``settings``' route and modes, and its
    trajectories, read where one holds every sample with margins (otherwise built
    and integrated again)."""
    from fem.flight.ascent.states import trajectories
    from fem.flight.ascent.variants import build_fleet
    from fem.flight.loop.trajectory_margins import trajectory_margins
    from fem.flight.search.solver import Solver
    from fem.flight.studies.margin_studies import mach_grid

    n = params.size
    out = {name: np.full(n, np.nan) for name in names}
    rows = np.flatnonzero(ok)
    if rows.size == 0:
        return out
    traj = None if flights is None else _flights_of(flights.groups, rows)
    if traj is None:  # their own vehicles and flights
        fleet, _ = build_fleet(vehicle, params.variants, n)
        p = params.with_fleet(fleet).take(rows).resolved(vehicle.chamber_pressure)
        traj = trajectories(vehicle, p)
    else:  # the search's
        p = params.take(rows).resolved(vehicle.chamber_pressure).with_fleet(traj.fleet)
    kernel = None if flights is None else flights.solver
    if kernel is None or kernel.loop is None or (kernel.method, kernel.k) != (
            settings.method, settings.modes):  # (the search's serves any of its samples)
        kernel = Solver(vehicle, settings.method, settings.modes, fleet=p.fleet, loop=True)
    grid = mach_grid(vehicle, p, mach["min"], mach["max"], settings.margin_points, traj)
    for name, values in trajectory_margins(kernel, p, grid, trajectory=traj).worst().items():
        if name in out:
            out[name][rows] = values
    return out


def _flights_of(flights: tuple, rows: np.ndarray):
    """The trajectories of the samples ``rows`` taken from the one of ``flights`` (pairs
    of sorted sample positions and their trajectories) that holds them all, or None."""
    for held, traj in flights:
        at = np.minimum(np.searchsorted(held, rows), held.size - 1)
        if held.size and np.array_equal(held[at], rows):
            return traj.take(at)
    return None


def _variants(vehicle: Vehicle, settings: dict | None, samples: pd.DataFrame
              ) -> tuple[Variants | None, list[str]]:
    """The chunk's vehicle changes and the names of their input columns."""
    if not settings:
        return None, []
    from workflows.campaigns.stiffness_field import (
        StiffnessField,
        coefficient_names,
        stiffness_expansion,
    )

    paths = list(settings["paths"])
    values = {path: samples[path].to_numpy(dtype=float) for path in paths}
    log, names, directions = None, [], {}
    if settings.get("field"):
        field = StiffnessField.model_validate(settings["field"])
        names = coefficient_names(field.terms)
        xi = samples[names].to_numpy(dtype=float)
        kl = stiffness_expansion(field, vehicle.spec)
        log = kl.field(xi)
        directions = dict(zip(names, kl.field(np.eye(kl.terms)), strict=True))
    return (Variants(values, frozenset(settings["scaled"]), log, directions),
            [*paths, *names])
