"""The task a worker runs: the onset Mach of one chunk of samples.

Pure function of its inputs (the vehicle's spec, the solver settings and the
chunk's parameter values), so the result of a chunk does not depend on which
worker runs it, when, or how often.
"""

import numpy as np
import pandas as pd

from fem.flight.onset import onset_mach
from fem.flight.parameters import NAMES, Parameters
from fem.flight.vehicle import Vehicle, VehicleSpec
from lvstab.errors import LvstabError

RESULT_COLUMNS = ("sample", *NAMES, "onset_mach", "onset_type", "censored", "at_start",
                  "branch", "frequency", "end_mach", "rigid_mach", "rigid_type", "status",
                  "message")


def evaluate_chunk(vehicle_spec: dict, solver: dict, mach: dict, samples: pd.DataFrame
                   ) -> pd.DataFrame:
    """One row per sample with the columns :data:`RESULT_COLUMNS`.

    ``samples`` has the column ``sample`` and one column per uncertain parameter (the
    others stay nominal); ``solver`` may name a model form (``model``) that replaces
    the vehicle's own. A chunk that fails as a whole is retried sample by sample,
    so one bad sample is stored with ``status = "failed"`` and its message while the
    others are computed.
    """
    import torch

    torch.set_num_threads(1)
    vehicle = Vehicle(VehicleSpec.model_validate(vehicle_spec)).with_model(solver.get("model"))
    params = Parameters(**{n: samples[n].to_numpy() for n in NAMES if n in samples})
    kwargs = {"mach_min": mach["min"], "mach_max": mach["max"], "method": solver["method"],
              "k": solver["modes"]}
    try:
        frames = [_frame(samples, onset_mach(vehicle, params, **kwargs))]
    except (LvstabError, ValueError, RuntimeError, np.linalg.LinAlgError):
        frames = []
        for i in range(len(samples)):
            one = samples.iloc[[i]]
            try:
                frames.append(_frame(one, onset_mach(vehicle, params.take([i]), **kwargs)))
            except (LvstabError, ValueError, RuntimeError, np.linalg.LinAlgError) as exc:
                frames.append(_failed(one, exc))
    return _complete(pd.concat(frames, ignore_index=True), samples, vehicle)


def _frame(samples: pd.DataFrame, onset) -> pd.DataFrame:
    return pd.DataFrame({
        "sample": samples["sample"].to_numpy(), "onset_mach": onset.mach,
        "onset_type": onset.type.astype(str), "censored": onset.censored,
        "at_start": onset.at_start, "branch": onset.branch, "frequency": onset.frequency,
        "end_mach": onset.end_mach,
        "rigid_mach": onset.rigid_mach, "rigid_type": onset.rigid_type.astype(str),
        "status": onset.status.astype(str), "message": onset.message.astype(str)})


def _failed(samples: pd.DataFrame, exc: Exception) -> pd.DataFrame:
    n = len(samples)
    return pd.DataFrame({
        "sample": samples["sample"].to_numpy(), "onset_mach": np.full(n, np.nan),
        "onset_type": [""] * n, "censored": np.zeros(n, dtype=bool),
        "at_start": np.zeros(n, dtype=bool), "branch": np.full(n, -1),
        "frequency": np.full(n, np.nan),
        "end_mach": np.full(n, np.nan), "rigid_mach": np.full(n, np.nan),
        "rigid_type": [""] * n, "status": ["failed"] * n,
        "message": [f"{type(exc).__name__}: {str(exc).splitlines()[0][:300]}"] * n})


def _complete(frame: pd.DataFrame, samples: pd.DataFrame, vehicle: Vehicle) -> pd.DataFrame:
    """Add every parameter's value (nominal where not sampled) in the fixed order."""
    nominal = {"stiffness_scale": 1.0, "normal_force_scale": 1.0, "nose_drag_scale": 1.0,
               "friction_scale": 1.0, "chamber_pressure": vehicle.chamber_pressure}
    for name in NAMES:
        frame[name] = samples[name].to_numpy() if name in samples else nominal[name]
    non_finite = frame["status"].eq("ok") & ~np.isfinite(frame["onset_mach"])
    frame.loc[non_finite, ["status", "message"]] = ["failed", "non-finite onset"]
    return frame[list(RESULT_COLUMNS)]
