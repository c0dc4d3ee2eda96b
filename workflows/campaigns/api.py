"""The plain batch API: the FE model's outputs for rows of inputs, as one DataFrame.

``lvstab.evaluate(inputs, vehicle=..., outputs=[...])`` is this module's
:func:`evaluate`; the OpenTURNS function (:mod:`workflows.interfaces.openturns_adapter`),
the UM-Bridge server (:mod:`workflows.interfaces.umbridge_server`) and the rare-event
studies (:mod:`workflows.studies.rare_events`) sit on its :class:`Evaluator`. Rows go
through the campaigns' own task (:func:`workflows.campaigns.evaluate.evaluate_chunk`):
in this process, or in chunks on a dask client when one is given, with the same
numbers either way.
"""

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from fem.flight.ascent.parameters import NAMES
from lvstab.errors import InputError
from workflows.campaigns.config import CampaignConfig, default_campaign, load_campaign
from workflows.campaigns.directory import resolve_vehicle

#: what :func:`evaluate` can compute, beside the onset (always)
OUTPUTS = ("onset", "gradient", "branches", "margins", "test_frequencies")
BRANCHES = 3  # bending modes whose own onsets ``outputs=["branches"]`` reports


class Evaluator:
    """Rows of input values (`n x d`, columns :attr:`names`) to result rows.

    ``config``: the campaign whose inputs, sweep and solver apply (its vehicle unless
    ``vehicle``, a spec dict, is given); ``client``: a ``distributed.Client`` (``None``:
    this process); ``calls`` counts the rows evaluated. ``beyond``: also the censored
    rows' continuation past the sweep's end (``beyond_mach``, :func:`fem.flight.search.onset.
    beyond_end`), for limit states; ``margins=False``: a controlled vehicle's margin
    columns left NaN, not computed (a study of the onset alone).
    """

    def __init__(self, config: CampaignConfig, *, client: object | None = None,
                 base: Path | None = None, vehicle: dict | None = None,
                 outputs: Sequence[str] = ("onset",), branches: int | None = None,
                 beyond: bool = False, margins: bool = True) -> None:
        unknown = sorted(set(outputs) - set(OUTPUTS))
        if unknown:
            raise InputError(f"outputs: expected some of {', '.join(OUTPUTS)}, got "
                             f"{', '.join(map(repr, unknown))}")
        self.client = client
        self.vehicle = vehicle if vehicle is not None else resolve_vehicle(config, base)
        if "margins" in outputs and self.vehicle.get("control") is None:
            raise InputError("outputs: 'margins' needs a vehicle with a control block "
                             "(docs/control.md), e.g. vehicle='default-controlled'")
        data = config.normalised()
        data["solver"]["gradients"] = "gradient" in outputs or config.solver.gradients
        if branches is None:
            branches = BRANCHES if "branches" in outputs else config.solver.branches
        data["solver"]["branches"] = branches
        if "test_frequencies" not in outputs:
            data["test_article"] = None  # the article's modes: only when asked for
        elif config.test_article is None:
            data.pop("test_article", None)  # the default article
        self.config = CampaignConfig.model_validate(data).bound(self.vehicle)
        settings, self.mach = self.config.task_settings()
        self.settings = settings.but(beyond=beyond, margins=margins)
        self.branches = branches
        self.calls = 0

    @property
    def names(self) -> tuple[str, ...]:
        """The inputs, in the order of an array's columns."""
        return tuple(self.config.names)

    def __call__(self, x: np.ndarray, *, gradients: bool | None = None) -> pd.DataFrame:
        """Result rows of ``x`` (`n x d`), in its order (``gradients``: override)."""
        from workflows.campaigns.evaluate import evaluate_chunk

        x = np.atleast_2d(np.asarray(x, dtype=float))
        if x.shape[1] != len(self.names):
            raise InputError(f"inputs: expected {len(self.names)} columns "
                             f"({', '.join(self.names)}), got {x.shape[1]}")
        frame = pd.DataFrame(x, columns=list(self.names))
        frame.insert(0, "sample", np.arange(len(frame)))
        settings = self.settings if gradients is None else self.settings.but(gradients=gradients)
        size = self.settings.chunk
        chunks = [frame.iloc[a : a + size].reset_index(drop=True)
                  for a in range(0, len(frame), size)]
        self.calls += len(frame)
        if self.client is None:
            parts = [evaluate_chunk(self.vehicle, settings, self.mach, c) for c in chunks]
        else:  # the vehicle spec (a few kB) goes with each task: nothing scattered whose
            # lifetime another study on the same client could end
            parts = self.client.gather([self.client.submit(
                evaluate_chunk, self.vehicle, settings, self.mach, c, pure=False)
                for c in chunks])
        if not parts:
            return pd.DataFrame(columns=list(self.names))
        return pd.concat(parts, ignore_index=True).sort_values("sample", ignore_index=True)


def campaign_of(campaign: CampaignConfig | str | Path | None, vehicle: str | dict | None
                ) -> tuple[CampaignConfig, Path | None, dict | None]:
    """The campaign (a config, a file, or ``None``: the built-in one), its base folder,
    and the vehicle spec dict when ``vehicle`` is one (a name or file replaces the
    campaign's vehicle in the config itself)."""
    if isinstance(campaign, CampaignConfig):
        config, base = campaign, None
    elif campaign is None:
        config, base = default_campaign(), None
    else:
        config, base = load_campaign(campaign)
    if vehicle is None or isinstance(vehicle, dict):
        return config, base, vehicle
    from fem.flight.definition.spec import BUILT_IN

    data = config.normalised()
    name = str(vehicle)  # a file the caller names: relative to where the caller is
    data["vehicle"] = name if name in BUILT_IN else str(Path(name).resolve())
    return CampaignConfig.model_validate(data), base, None


def evaluate(inputs: pd.DataFrame | np.ndarray, *, vehicle: str | dict | None = None,
             outputs: Sequence[str] = ("onset",), campaign: CampaignConfig | str | Path
             | None = None, client: object | None = None) -> pd.DataFrame:
    """The FE model's outputs for each row of ``inputs``.

    Parameters
    ----------
    inputs : pandas.DataFrame or numpy.ndarray
        A DataFrame with a column per input (any of the five named parameters of
        ``fem.flight.ascent.parameters.NAMES``, the others nominal; with ``campaign``, its
        inputs), or an array `n x d` whose columns are the campaign's inputs in order
        (the built-in campaign: the five).
    vehicle : str or dict, optional
        ``default``, ``default-controlled``, a vehicle file, or a spec dict; default:
        the campaign's vehicle.
    outputs : sequence of str
        Beside the onset (always): ``gradient`` (``d_onset_d_<name>``), ``branches``
        (bending modes 1-3's own onsets), ``margins`` (a controlled vehicle's worst
        margins), ``test_frequencies`` (the campaign's test article).
    campaign : CampaignConfig or path, optional
        Whose inputs, sweep range and solver settings apply; default the built-in one.
    client : distributed.Client, optional
        Where the rows are computed, in chunks; default this process.

    Returns
    -------
    pandas.DataFrame
        One row per input row, in order: the campaign's result columns
        (docs/campaign-format.md): the inputs, ``onset_mach``, ``censored``, ``status``
        and the others.
    """
    config, base, spec = campaign_of(campaign, vehicle)
    if isinstance(inputs, pd.DataFrame):
        names = list(inputs.columns)
        allowed = set(config.names) | set(NAMES)
        unknown = [n for n in names if n not in allowed]
        if unknown:
            raise InputError(f"inputs: unknown column {unknown[0]!r}; expected some of "
                             f"{', '.join(sorted(allowed))}")
        missing = [n for n in config.names if n not in names and n not in NAMES]
        if missing:
            raise InputError(f"inputs: the campaign's input {missing[0]!r} has no column")
        if any(n not in config.names for n in names):  # named parameters it does not vary
            data = config.normalised()
            data["correlation"] = None  # only sampling uses it; the rows are given
            for n in names:
                if n not in config.names:
                    data["parameters"][n] = {"dist": "normal", "mean": 1.0, "std": 1.0}
            config = CampaignConfig.model_validate(data)
        evaluator = Evaluator(config, client=client, base=base, vehicle=spec,
                              outputs=outputs)
        nominal = _nominal(evaluator)
        x = np.column_stack([inputs[n].to_numpy(dtype=float) if n in inputs
                             else np.full(len(inputs), nominal[n]) for n in evaluator.names])
    else:
        evaluator = Evaluator(config, client=client, base=base, vehicle=spec,
                              outputs=outputs)
        x = np.asarray(inputs, dtype=float)
        if x.ndim != 2:
            raise InputError(f"inputs: expected a 2-D array (rows x "
                             f"{len(evaluator.names)}), got {x.ndim} dimension(s)")
    if not np.all(np.isfinite(x)):
        raise InputError("inputs: expected finite numbers, got NaN or infinity")
    return evaluator(x).drop(columns="sample")


def _nominal(evaluator: Evaluator) -> dict[str, float]:
    """The nominal values of the five named parameters for the evaluator's vehicle."""
    from fem.flight.ascent.parameters import nominal_values

    return nominal_values(float(evaluator.vehicle["motor"]["chamber_pressure"]))
