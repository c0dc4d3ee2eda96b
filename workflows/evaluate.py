"""The task a worker runs: the onset Mach of one chunk of samples.

Pure function of its inputs (the vehicle's spec, the solver settings and the
chunk's parameter values), so the result of a chunk does not depend on which
worker runs it, when, or how often.
"""

import numpy as np
import pandas as pd

from fem.flight.onset import onset_mach
from fem.flight.parameters import NAMES, Parameters, nominal_values
from fem.flight.variants import Variants
from fem.flight.vehicle import Vehicle, VehicleSpec
from workflows.columns import gradient_column, result_columns


def evaluate_chunk(vehicle_spec: dict, solver: dict, mach: dict, samples: pd.DataFrame
                   ) -> pd.DataFrame:
    """One row per sample with the columns :data:`workflows.columns.RESULT_COLUMNS` (and, with
    ``solver["gradients"]``, the onset's derivatives :data:`GRADIENT_COLUMNS`).

    ``samples`` has the column ``sample`` and one column per uncertain parameter (the
    others stay nominal); ``solver`` may name a model form (``model``) that replaces
    the vehicle's own, and the campaign's vehicle paths and stiffness field
    (``variants``: ``paths``, ``scaled``, ``field``; their columns follow the five
    named parameters in the result). A sample the kernel cannot compute is stored with
    ``status = "failed"`` and its reason (:func:`fem.flight.onset.onset_mach` isolates
    it), while the others are computed.
    """
    import torch

    torch.set_num_threads(1)
    vehicle = Vehicle(VehicleSpec.model_validate(vehicle_spec)).with_model(solver.get("model"))
    variants, extra = _variants(vehicle, solver.get("variants"), samples)
    params = Parameters(**{n: samples[n].to_numpy() for n in NAMES if n in samples},
                        variants=variants)
    gradients = bool(solver.get("gradients", False))
    onset = onset_mach(vehicle, params, mach_min=mach["min"], mach_max=mach["max"],
                       method=solver["method"], k=solver["modes"], gradient=gradients)
    frame = pd.DataFrame({
        "sample": samples["sample"].to_numpy(), "onset_mach": onset.mach,
        "onset_type": onset.type, "censored": onset.censored,
        "at_start": onset.at_start, "branch": onset.branch, "frequency": onset.frequency,
        "end_mach": onset.end_mach, "rigid_mach": onset.rigid_mach,
        "rigid_type": onset.rigid_type, "status": onset.status.astype(str),
        "message": onset.message.astype(str)})
    nominal = nominal_values(vehicle.chamber_pressure)
    for name in NAMES:  # every parameter's value, nominal where not sampled
        frame[name] = samples[name].to_numpy() if name in samples else nominal[name]
    for name in extra:
        frame[name] = samples[name].to_numpy(dtype=float)
    if gradients:  # dM*/dtheta (NaN where undefined: censored, at the start, failed)
        for j, name in enumerate(onset.gradient_names):
            frame[gradient_column(name)] = onset.gradient[:, j]
    return frame[list(result_columns(gradients, extra))]


def _variants(vehicle: Vehicle, settings: dict | None, samples: pd.DataFrame
              ) -> tuple[Variants | None, list[str]]:
    """The chunk's vehicle changes and the names of their input columns."""
    if not settings:
        return None, []
    from workflows.config import StiffnessField, coefficient_names, stiffness_expansion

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
