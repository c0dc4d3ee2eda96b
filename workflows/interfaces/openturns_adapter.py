"""lvstab's FE model as an OpenTURNS function, and a campaign's inputs as an OpenTURNS
distribution, so that OpenTURNS' own algorithms (FORM, SORM, importance sampling,
subset sampling, Sobol' indices, kriging) run on it without glue.

    import openturns as ot
    from workflows.interfaces.openturns_adapter import joint_distribution, onset_function

    f = onset_function()                     # the built-in campaign's inputs, in order
    X = ot.RandomVector(joint_distribution())
    event = ot.ThresholdEvent(ot.CompositeRandomVector(f, X), ot.Less(), 0.65)
    solver = ot.AbdoRackwitz()
    solver.setStartingPoint(X.getMean())
    form = ot.FORM(solver, event)
    form.run()
    print(form.getResult().getHasoferReliabilityIndex())

A whole ``Sample`` is one batch of the FE model (:class:`workflows.campaigns.api.Evaluator`, on
a dask client when given); the gradient is the onset's own (``dM*/dtheta`` by the
implicit function theorem, :mod:`fem.flight.search.gradient`), in the physical units OpenTURNS
works in.
"""

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from lvstab.errors import InputError
from uq.distributions import LogNormal, Normal, TruncNormal, Uniform
from workflows.campaigns.api import Evaluator, campaign_of
from workflows.campaigns.columns import (
    branch_column,
    campaign_columns,
    gradient_column,
    swept_onsets,
)
from workflows.campaigns.config import CampaignConfig

ONSET = "onset"  # the onset Mach: censored at the sweep's end, a failed solve at its start


class _Outputs:
    """Result rows to the function's output columns, and their gradients."""

    def __init__(self, evaluator: Evaluator, outputs: Sequence[str]) -> None:
        self.evaluator, self.outputs = evaluator, tuple(outputs)
        self.start = float(evaluator.mach["min"])

    def values(self, r) -> np.ndarray:
        """`n x m`; a failed solve's onset at the sweep's start (a failure for every
        threshold inside the sweep: an unknown never passes for safe, and OpenTURNS
        gets a finite number), its other outputs NaN."""
        ok = r["status"].eq("ok").to_numpy()
        columns = []
        for name in self.outputs:
            v = swept_onsets(r) if name == ONSET else r[name].to_numpy(dtype=float)
            columns.append(np.where(ok, v, self.start if name == ONSET else np.nan))
        return np.column_stack(columns)

    def gradient_columns(self, name: str) -> list[str]:
        names = self.evaluator.names
        if name == ONSET:
            return [gradient_column(n) for n in names]
        if name.startswith("branch_") and name.endswith("_onset_mach"):
            k = int(name.split("_")[1])
            return [branch_column(k, n) for n in names]
        raise InputError(f"outputs: no gradient of {name!r}; gradients: onset, "
                         f"branch_<k>_onset_mach")


def onset_function(source: CampaignConfig | str | Path | None = None, *,
                   outputs: Sequence[str] = (ONSET,), vehicle: str | dict | None = None,
                   client: object | None = None, gradient: bool = True):
    """An ``openturns.Function`` from the campaign's inputs (in its order) to ``outputs``.

    Parameters
    ----------
    source : CampaignConfig or path, optional
        The campaign (default: the built-in one): its inputs, sweep range, solver.
    outputs : sequence of str
        ``onset`` (the onset Mach: censored at the sweep's end, a failed solve at the
        sweep's start) or any result column (docs/campaign-format.md), e.g.
        ``frequency``, ``branch_2_onset_mach`` (computed when asked for), a controlled
        vehicle's ``rigid_phase_margin_deg``.
    vehicle : str or dict, optional
        Replaces the campaign's vehicle.
    client : distributed.Client, optional
        Where each ``Sample`` is computed (in chunks); default this process.
    gradient : bool
        Give the function the onset's own gradient (of ``onset`` and the branches'
        onsets; an output without one gets OpenTURNS' finite differences).

    ``function.evaluator`` (a :class:`workflows.campaigns.api.Evaluator`) counts the FE rows.
    """
    import openturns as ot

    config, base, spec = campaign_of(source, vehicle)
    wanted = {"branches"} if any(o.startswith("branch_") for o in outputs) else set()
    if any(o.endswith(("_margin_db", "_margin_deg", "_margin_ratio")) for o in outputs):
        wanted.add("margins")
    if any(o.startswith("test_frequency_") for o in outputs):
        wanted.add("test_frequencies")
    evaluator = Evaluator(config, client=client, base=base, vehicle=spec,
                          outputs=("onset", *sorted(wanted)))
    known = (ONSET, *campaign_columns(evaluator.config, evaluator.vehicle))
    unknown = [o for o in outputs if o not in known or o in ("sample", "status", "message")]
    if unknown:
        raise InputError(f"outputs: expected onset or a numeric result column "
                         f"(docs/campaign-format.md), got {unknown[0]!r}")
    out = _Outputs(evaluator, outputs)
    d, m = len(evaluator.names), len(outputs)
    exact = gradient and all(o == ONSET or o.startswith("branch_") for o in outputs)

    def values(sample) -> list[list[float]]:
        x = np.asarray(sample, dtype=float).reshape(-1, d)
        return out.values(evaluator(x, gradients=False)).tolist()

    def jacobian(point) -> list[list[float]]:
        r = evaluator(np.asarray(point, dtype=float)[None], gradients=True)
        rows = [r[out.gradient_columns(name)].to_numpy(float)[0] for name in outputs]
        return np.column_stack(rows).tolist()  # OpenTURNS' gradient: d x m

    function = ot.PythonFunction(d, m, func_sample=values,
                                 gradient=jacobian if exact else None)
    function.setInputDescription(list(evaluator.names))
    function.setOutputDescription(list(outputs))
    function.evaluator = evaluator
    return function


def joint_distribution(source: CampaignConfig | str | Path | None = None):
    """The campaign's inputs as an ``openturns.JointDistribution``: each marginal as
    OpenTURNS has it, joined by the normal copula of the campaign's correlation (of
    the underlying normals, as :class:`uq.space.InputSpace` has it)."""
    import openturns as ot

    config, _, _ = campaign_of(source, None)
    space = config.space
    marginals = [_marginal(m, name) for m, name in zip(space.marginals, space.names,
                                                       strict=True)]
    R = space.correlation
    copula = (ot.IndependentCopula(space.dimension) if R is None
              else ot.NormalCopula(ot.CorrelationMatrix(np.asarray(R).tolist())))
    joint = ot.JointDistribution(marginals, copula)
    joint.setDescription(list(space.names))
    return joint


def _marginal(m, name: str):
    """One of ``uq.distributions``' marginals as an OpenTURNS distribution."""
    import openturns as ot

    if isinstance(m, Normal):
        out = ot.Normal(m.mean, m.std)
    elif isinstance(m, LogNormal):
        out = ot.LogNormalMuSigma(m.mean, m.std, 0.0).getDistribution()
    elif isinstance(m, Uniform):
        out = ot.Uniform(m.low, m.high)
    elif isinstance(m, TruncNormal):
        out = ot.TruncatedNormal(m.mean, m.std, m.low, m.high)
    else:  # a new kind of marginal must be added here, not guessed
        raise InputError(f"{name}: no OpenTURNS form of a {type(m).__name__} marginal")
    out.setDescription([name])
    return out
