"""The limit states of a campaign's vehicle on the finite element model, for uq's
rare-event methods.

The onset's limit state is ``g(u) = M*(x(u)) - m_req`` with ``x(u)`` the campaign's
Nataf transform (:class:`uq.space.InputSpace`): failure where the elastic onset is below
``m_req``. A censored run counts past its sweep end (above ``m_req``: safe), at its
growth rates' continuation where one rises (:func:`fem.flight.search.beyond_end.beyond_end`),
a run unstable at the sweep start at the start (a failure below ``m_req``), and a failed
solve as a failure (``g = -inf``), so an unknown never passes for safe. Its gradient is
the onset's own (:mod:`fem.flight.search.gradient`) taken to ``u`` by the transform's Jacobian
(:func:`fe_limit_state`). Beside it: each bending branch's own onset
(:func:`branch_limit_states`), a margin below its requirement (:func:`target_limit_state`),
and the union of the onset and margin events (:func:`union_limit_state`), with the checks
of the options that ask for them.
"""

from pathlib import Path

import numpy as np
import pandas as pd

from fem.flight.loop.trajectory_margins import WORST
from lvstab.errors import InputError
from uq.model import Predicted
from uq.rare_events import (
    LimitState,
    physical_limit_state,
)
from workflows.campaigns.api import Evaluator
from workflows.campaigns.columns import (
    MARGIN_COLUMNS,
    beyond_column,
    branch_column,
    gradient_column,
    swept_onsets,
)
from workflows.campaigns.columns import onsets as onsets_of
from workflows.campaigns.config import CampaignConfig


class FiniteElementOnsets(Evaluator):
    """Onsets of rows of parameter values (`n x d`, the config's names), computed in
    chunks on a dask client by the campaigns' task (:class:`workflows.campaigns.api.Evaluator`;
    gradients only when a call asks); ``calls`` counts the rows. With ``branches``, each
    bending branch's own onset too.

    A :class:`uq.model.Model` like the surrogate (:meth:`predict`: the onset with a
    standard deviation of zero), so that ``uq`` treats both alike.
    """

    def __init__(self, config: CampaignConfig, client: object, *,
                 base: Path | None = None, vehicle: dict | None = None,
                 branches: int = 0, margins: bool = False) -> None:
        super().__init__(config, client=client, base=base, vehicle=vehicle,
                         branches=branches, beyond=True, margins=margins)

    def __call__(self, x: np.ndarray, *, gradients: bool = False) -> pd.DataFrame:
        return super().__call__(x, gradients=gradients)

    def onset(self, x: np.ndarray) -> np.ndarray:
        """Onset Mach per row: censored at +inf, failed solves NaN."""
        return onsets_of(self(x))

    def predict(self, x: np.ndarray) -> Predicted:
        """:meth:`onset` as a :class:`uq.model.Prediction`: exact (``std`` 0) and
        nowhere out of its domain."""
        onset = self.onset(x)
        return Predicted(onset, np.zeros(onset.shape))


def _continued(r: pd.DataFrame, branch: int | None = None) -> np.ndarray:
    """Rows whose censored onset (or bending branch ``branch``'s) is continued past the
    sweep's end (:func:`workflows.campaigns.columns.beyond_column`)."""
    column = beyond_column(branch=branch)
    if column not in r:
        return np.zeros(len(r), dtype=bool)
    censored = r["censored" if branch is None else f"branch_{branch}_censored"]
    return censored.to_numpy(bool) & np.isfinite(r[column].to_numpy(float))


def _margin(r: pd.DataFrame, m_req: float, branch: int | None = None) -> np.ndarray:
    """``g`` of result rows: the onset minus ``m_req``, or bending mode ``branch``'s own
    onset; censored: its continuation past the sweep's end where one is computed, else
    the end; failed solves ``-inf``."""
    onset = (swept_onsets(r) if branch is None
             else np.array(r[branch_column(branch)], dtype=float))
    continued = _continued(r, branch)
    onset[continued] = r[beyond_column(branch=branch)].to_numpy(float)[continued]
    return np.where(r["status"].eq("ok"), onset - m_req, -np.inf)


def _slopes(r: pd.DataFrame, names, branch: int | None = None) -> np.ndarray:
    """The gradients of :func:`_margin` (`n x d`, physical units): the onset's (or the
    branch's), the continuation's where a censored one is continued."""
    own = [gradient_column(n) if branch is None else branch_column(branch, n) for n in names]
    slopes = np.array(r[own], dtype=float)  # a copy: the frame's may be read-only
    continued = _continued(r, branch)
    slopes[continued] = r[[beyond_column(n, branch) for n in names]].to_numpy(float)[continued]
    return slopes


def fe_limit_state(onsets: FiniteElementOnsets, m_req: float) -> LimitState:
    """``g(u)`` of the FE model, with its gradient (the onset's, in physical units;
    :func:`uq.rare_events.physical_limit_state` takes both to standard normal space).

    A censored row counts at its continuation past the sweep's end (above ``m_req``,
    safe, as the end itself is), with that continuation's gradient: a vehicle stable
    over the whole sweep at the origin (a closed loop) still shows FORM and the
    subset levels the way to its failure regions, where a constant would show none.
    """
    space = onsets.config.space

    def with_gradient(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        r = onsets(x, gradients=True)
        return _margin(r, m_req), _slopes(r, space.names)

    return physical_limit_state(space, lambda x: _margin(onsets(x), m_req), with_gradient)


def branch_limit_states(onsets: FiniteElementOnsets, m_req: float) -> list[LimitState]:
    """``g_k(u) = onset_k - m_req`` of each bending branch ``k = 1 .. onsets.branches``:
    the components of the series system ``g = min_k g_k`` (exactly where the lowest
    onset is one of theirs), each with its own onset's gradient (a censored branch's:
    its continuation past the sweep's end, as in :func:`fe_limit_state`)."""
    space = onsets.config.space

    def component(k: int) -> LimitState:
        def with_gradient(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            r = onsets(x, gradients=True)
            return _margin(r, m_req, k), _slopes(r, space.names, k)

        return physical_limit_state(space, lambda x: _margin(onsets(x), m_req, k),
                                    with_gradient)

    return [component(k) for k in range(1, onsets.branches + 1)]


#: a controlled vehicle's margins that can be a limit state (docs/control.md), and
#: whether failure is the value above the limit (the lower gain margin is negative)
TARGETS = {name: WORST.get(name) == "max" for name in MARGIN_COLUMNS}

TARGET_STEP = 1e-3  # forward-difference step in u: margins from grid maxima are not finer


def target_limit_state(onsets: FiniteElementOnsets, target: str, limit: float) -> LimitState:
    """``g`` of a margin: ``value - limit`` (``limit - value`` for the lower gain
    margin), failure where it is negative. No crossover anywhere (NaN) cannot fail
    (``+inf``); a failed solve counts as a failure (``-inf``). FORM's gradients by
    forward differences of step :data:`TARGET_STEP` in ``u``."""
    space = onsets.config.space
    return LimitState(lambda u: _event(onsets(space.from_standard_normal(u)), target, limit),
                      space.dimension, step=TARGET_STEP)


def _event(r: pd.DataFrame, name: str, limit: float) -> np.ndarray:
    """``g`` of result rows for the margin ``name`` and its ``limit`` (failure where
    negative): see :func:`target_limit_state`."""
    v = r[name].to_numpy(float)
    g = (limit - v) if TARGETS[name] else (v - limit)
    g = np.where(np.isnan(v), np.inf, g)
    return np.where(r["status"].eq("ok"), g, -np.inf)


def event_values(r: pd.DataFrame, m_req: float, events: list[tuple[str, float]]
                 ) -> np.ndarray:
    """``g_k`` of result rows for each failure event: the onset's (column 0, as
    :func:`_margin`) and each margin's ``(name, limit)`` (as :func:`target_limit_state`):
    `n x (1 + len(events))`, failure where negative."""
    return np.column_stack([_margin(r, m_req),
                            *(_event(r, name, limit) for name, limit in events)])


def union_limit_state(onsets: FiniteElementOnsets, m_req: float,
                      events: list[tuple[str, float]]) -> LimitState:
    """``g = min_k g_k`` over the onset and each margin's event, all from one FE call
    per row (:func:`event_values`); failure where any event fails. The components have
    their own units (Mach, dB, degrees, ratios): only the sign of the least is used.
    FORM's gradient by forward differences (a margin's has no other)."""
    space = onsets.config.space

    def values(x: np.ndarray) -> np.ndarray:
        return event_values(onsets(x), m_req, events).min(axis=1)

    return LimitState(lambda u: values(space.from_standard_normal(u)), space.dimension,
                      step=TARGET_STEP)


def parse_events(items: list[str] | None) -> list[tuple[str, float]]:
    """``--event NAME=LIMIT`` items as ``(name, limit)``; one-line errors naming the
    allowed margins."""
    out = []
    for item in items or ():
        name, sep, value = item.partition("=")
        try:
            limit = float(value) if sep else float("nan")
        except ValueError:
            limit = float("nan")
        if name not in TARGETS or not np.isfinite(limit):
            raise InputError(f"--event: expected NAME=LIMIT with NAME one of "
                             f"{', '.join(TARGETS)} and a finite LIMIT, got {item!r}")
        out.append((name, limit))
    return out


def check_options(vehicle: dict, *, target: str | None = None, limit: float | None = None,
                  branches: int = 0, events: list[tuple[str, float]] | None = None) -> None:
    """One-line errors for a study's limit-state options that cannot go together, or
    that the vehicle cannot give (margins without a control block)."""
    if branches and target is not None:
        raise InputError("--branches: the onset's own branches; not with --target")
    if events and (target is not None or branches):
        raise InputError("--event: the union of the onset and margins' events; not with "
                         "--target or --branches")
    if events and vehicle.get("control") is None:
        raise InputError("--event: the campaign's vehicle has no control block, so no "
                         "margins (docs/control.md)")
    check_target(vehicle, target, limit)


def check_target(vehicle: dict, target: str | None, limit: float | None) -> None:
    """One-line errors for ``--target`` and ``--limit``."""
    if target is None and limit is None:
        return
    if target is None or limit is None:
        raise InputError("--target and --limit: give both (a margin and its requirement)")
    if target not in TARGETS:
        raise InputError(f"--target: expected one of {', '.join(TARGETS)}, got {target!r}")
    if vehicle.get("control") is None:
        raise InputError("--target: the campaign's vehicle has no control block, so no "
                         "margins (docs/control.md)")
    if not np.isfinite(limit):
        raise InputError(f"--limit: expected a finite number, got {limit}")
