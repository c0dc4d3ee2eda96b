"""Design study files (docs/design.md): a campaign file with a ``study`` block.

The campaign's keys give the vehicle, the uncertain inputs (``parameters``: any campaign
file can be turned into a study) and the samples every design is scored on (``design``:
common random numbers); the ``study`` block the design variables with their bounds, an
optional structural choice of filters to add, the requirements the study adds to the
vehicle's, the objective, the optimiser's budget and the fresh samples of the
confirmation.
"""

from typing import Annotated, Literal

from pydantic import Discriminator, Field, Tag, model_validator

from lvstab.schema import Strict

OBJECTIVES = ("probability", "quantile")
FIRST_EVENTS = ("closed_loop", "crossover", "step_rise", "step_overshoot", "nominal")


class Bound(Strict):
    """A design variable's range; ``log``: searched on a log scale (both ends > 0)."""

    low: float
    high: float
    log: bool = False

    @model_validator(mode="after")
    def _ordered(self) -> "Bound":
        if not self.low < self.high:
            raise ValueError(f"expected low < high, got {self.low:g}, {self.high:g}")
        if self.log and self.low <= 0:
            raise ValueError("log: expected low > 0")
        return self


class Choice(Strict):
    """A discrete design variable: one of ``choices`` (e.g. the rate gyro's station)."""

    choices: list[float] = Field(min_length=2)

    @model_validator(mode="after")
    def _distinct(self) -> "Choice":
        if len(set(self.choices)) < len(self.choices):
            raise ValueError(f"choices: expected distinct values, got {self.choices}")
        return self

    @property
    def low(self) -> float:
        return min(self.choices)

    @property
    def high(self) -> float:
        return max(self.choices)

    @property
    def log(self) -> bool:
        return False


class StepSpec(Strict):
    """Step-response requirements of the attitude command at named flight states ``at``
    (Mach; a data book's own axis), on each sample (:func:`fem.flight.loop.responses.
    command_steps`): the 10-90 % rise time at most ``rise_time_max`` (s) and the
    overshoot at most ``overshoot_max`` (a fraction of the command), over ``duration``
    seconds in steps of ``dt``."""

    at: list[float] = Field(min_length=1)
    rise_time_max: float | None = Field(None, gt=0)
    overshoot_max: float | None = Field(None, ge=0)
    duration: float = Field(5.0, gt=0, le=100)
    dt: float = Field(0.01, gt=0)

    @model_validator(mode="after")
    def _something_required(self) -> "StepSpec":
        if self.rise_time_max is None and self.overshoot_max is None:
            raise ValueError("expected rise_time_max or overshoot_max (or both)")
        if self.duration / self.dt > 20_000:
            raise ValueError(f"dt: {self.dt:g} s gives over 20000 steps in "
                             f"{self.duration:g} s; expected dt >= {self.duration / 20_000:g}")
        if self.rise_time_max is not None and self.rise_time_max >= self.duration:
            raise ValueError("rise_time_max: expected below the duration")
        return self


def _kind(value) -> str:
    return "choice" if isinstance(value, Choice) or (
        isinstance(value, dict) and "choices" in value) else "bound"


Variable = Annotated[Annotated[Bound, Tag("bound")] | Annotated[Choice, Tag("choice")],
                     Discriminator(_kind)]


class StudyBlock(Strict):
    """The study's own keys (docs/design.md)."""

    variables: dict[str, Variable] = Field(default_factory=dict)  # control/..., tanks/...
    # a structural choice: name -> the filters added (each a filter of the vehicle file's
    # form whose numbers may be bounds {low, high}); "none": [] adds none
    filters: dict[str, list[dict]] | None = None
    objective: Literal[OBJECTIVES] = "probability"
    quantile: float = Field(0.1, gt=0, lt=1)  # the quantile objective's
    trials: int = Field(100, ge=1, le=100_000)
    seed: int = 0  # the optimiser's
    points: int | None = Field(None, ge=2, le=500)  # flight states; None: solver.margin_points
    crossover_min: float | None = Field(None, gt=0)  # rad/s: the rigid crossover's floor
    closed_loop_stable: bool = True  # a closed loop unstable at a state fails
    steps: StepSpec | None = None  # the attitude command's step responses
    # the requirements counted (names of the events: rigid_gain_low, rigid_gain_high,
    # rigid_phase, bending_<i>, slosh_<i>, closed_loop, crossover, step_rise,
    # step_overshoot); None: every one the vehicle and the study have
    require: list[str] | None = Field(None, min_length=1)
    # the nominal inputs' design meets every counted requirement at every state: a
    # constraint (optuna's constrained TPE), beside the objective over the samples
    nominal_margins: bool = False
    jobs: int = Field(1, ge=1, le=64)  # designs scored at once (threads); 1: reproducible
    # the trials' optuna storage URL (a database every dask worker reaches); None: the
    # study directory's sqlite file study.db
    storage: str | None = None
    confirm_samples: int = Field(1024, ge=1, le=100_000)
    confirm_seed: int | None = None  # default: the scoring samples' seed + 1

    @model_validator(mode="after")
    def _something_to_design(self) -> "StudyBlock":
        if not self.variables and not self.filters:
            raise ValueError("variables: expected at least one design variable or a "
                             "choice of filters")
        return self
