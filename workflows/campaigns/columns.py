"""The columns of a campaign's result parts (docs/campaign-format.md)."""

import numpy as np

from fem.flight.ascent.parameters import NAMES

RESULT_COLUMNS = ("sample", *NAMES, "onset_mach", "onset_type", "censored", "at_start",
                  "branch", "frequency", "end_mach", "rigid_mach", "rigid_type", "status",
                  "message")



#: a controlled vehicle's columns (docs/campaign-format.md): the branch that goes unstable
#: in the closed loop and each margin's worst value along the trajectory, the bending
#: modes' as the ratio to their requirement (their kind decides dB or degrees)
MARGIN_COLUMNS = ("rigid_gain_margin_low_db", "rigid_gain_margin_high_db",
                  "rigid_phase_margin_deg", "disk_gain_margin_db",
                  *(f"bending_{k}_margin_ratio" for k in range(1, 5)))
CONTROL_COLUMNS = ("loop_branch", *MARGIN_COLUMNS)
# a controlled sample flown in time (solver.time_domain): diverged after a 1 degree
# attitude error, the Mach number where that started, the peak gimbal angle (deg) and
# the peak bending moment at mid-length (N m)
TIME_COLUMNS = ("time_diverged", "time_divergence_mach", "time_peak_gimbal_deg",
                "time_peak_moment")


def gradient_column(name: str) -> str:
    """The column of ``dM*/dtheta`` for the input ``name`` (with ``solver.gradients``)."""
    return f"d_onset_d_{name}"


GRADIENT_COLUMNS = tuple(gradient_column(name) for name in NAMES)


def test_frequency_columns(modes: int) -> tuple[str, ...]:
    """The test article's frequencies a sample records: ``test_frequency_1`` ... (Hz)."""
    return tuple(f"test_frequency_{k}" for k in range(1, modes + 1))


test_frequency_columns.__test__ = False  # not a pytest function


def branch_column(k: int, name: str | None = None) -> str:
    """The column of bending mode ``k``'s own onset (``solver.branches``), or with
    ``name`` of its ``dM_k/dtheta``."""
    return f"branch_{k}_onset_mach" if name is None else f"d_branch_{k}_onset_d_{name}"


def branch_columns(branches: int, gradients: bool = False, names: tuple = ()
                   ) -> tuple[str, ...]:
    """Per branch ``k = 1 .. branches``: its onset (the sweep end where censored), the
    censored flag, and with ``gradients`` its derivatives by each of ``names``."""
    out: list[str] = []
    for k in range(1, branches + 1):
        out += [branch_column(k), f"branch_{k}_censored"]
        if gradients:
            out += [branch_column(k, name) for name in names]
    return tuple(out)


def beyond_column(name: str | None = None, branch: int | None = None) -> str:
    """The column of a censored sample's continuation past the sweep's end
    (:func:`fem.flight.search.beyond_end.beyond_end`), or with ``name`` of its derivative; with
    ``branch`` those of bending branch ``branch``'s own censored onset."""
    head = "" if branch is None else f"branch_{branch}_"
    return f"{head}beyond_mach" if name is None else f"d_{head}beyond_d_{name}"


def result_columns(gradients: bool = False, extra: list[str] | tuple = (),
                   control: bool = False, test_modes: int = 0,
                   branches: int = 0, beyond: bool = False, slosh: int = 0,
                   time_domain: bool = False) -> tuple[str, ...]:
    """The columns of a part: :data:`RESULT_COLUMNS` with the campaign's ``extra`` inputs
    (vehicle paths, field coefficients) after the five named parameters, then the
    gradients if computed (of the five, then of the ``extra``), then for a controlled
    vehicle :data:`CONTROL_COLUMNS` (and its tanks' ``slosh`` modes' margin ratios,
    :func:`slosh_columns`; with ``time_domain`` :data:`TIME_COLUMNS`), then the test
    article's ``test_modes`` frequencies,
    then the ``branches``' own onsets (:func:`branch_columns`), then with ``beyond``
    (the rare-event studies' rows, never a campaign's) :func:`beyond_column` and its
    derivatives, the onset's and each branch's."""
    head = RESULT_COLUMNS[: 1 + len(NAMES)]
    slopes = GRADIENT_COLUMNS + tuple(gradient_column(name) for name in extra)
    names = (*NAMES, *extra)
    continued = tuple(column for k in (None, *range(1, branches + 1)) for column in
                      (beyond_column(branch=k),
                       *(beyond_column(name, k) for name in names if gradients))
                      ) if beyond else ()
    return (head + tuple(extra) + RESULT_COLUMNS[1 + len(NAMES):]
            + (slopes if gradients else ())
            + ((*CONTROL_COLUMNS, *slosh_columns(slosh)) if control else ())
            + (TIME_COLUMNS if control and time_domain else ())
            + test_frequency_columns(test_modes)
            + branch_columns(branches, gradients, (*NAMES, *extra)) + continued)


def slosh_columns(modes: int) -> tuple[str, ...]:
    """The slosh modes' margin ratios a controlled vehicle with tanks records."""
    return tuple(f"slosh_{k}_margin_ratio" for k in range(1, modes + 1))


def tank_slosh(vehicle: dict) -> int:
    """How many slosh modes a segment vehicle's tanks have (its spec as a plain dict;
    at most the margins' :data:`fem.flight.loop.residues.N_SLOSH`, 4)."""
    return min(4, sum(int(t.get("modes", 1)) for t in vehicle.get("tanks") or []))


def campaign_columns(config, vehicle: dict) -> list[str]:
    """The result columns of a campaign (its config and vehicle spec dict)."""
    if vehicle.get("kind") == "databook":
        return book_columns(config.names, book_slosh(vehicle))
    article = config.test_article
    return list(result_columns(config.solver.gradients, config.extra_inputs,
                               controlled(vehicle), 0 if article is None else article.modes,
                               config.solver.branches, slosh=tank_slosh(vehicle),
                               time_domain=config.solver.time_domain))


def book_columns(names: list[str], slosh: int = 0) -> list[str]:
    """The result columns of a campaign on a data-book vehicle with the inputs ``names``
    and ``slosh`` slosh modes (workflows.campaigns.databook)."""
    return ["sample", *names, "closed_loop_stable", "onset_axis", *MARGIN_COLUMNS,
            *slosh_columns(slosh), "status", "message"]


def book_slosh(vehicle: dict) -> int:
    """How many slosh modes a data book's flight points list."""
    points = vehicle.get("flight_points") or [{}]
    return len(points[0].get("slosh") or [])


def controlled(vehicle: dict) -> bool:
    """Whether a campaign's vehicle (its spec as a plain dict) has an attitude loop."""
    return vehicle.get("control") is not None


def swept_onsets(results) -> np.ndarray:
    """Onset Mach of result rows with a censored run at its sweep's end (what a limit
    state sees: above every threshold inside the sweep); failed rows as stored."""
    return np.where(results["censored"], results["end_mach"],
                    results["onset_mach"]).astype(float)


def onsets(results) -> np.ndarray:
    """Onset Mach of result rows (a frame of these columns): censored +inf, failed NaN."""
    onset = np.where(results["censored"], np.inf, results["onset_mach"].to_numpy(float))
    return np.where(results["status"].eq("ok"), onset, np.nan)


def belongs(frame, columns: list[str], samples: np.ndarray) -> bool:
    """Whether a part's ``frame`` has the campaign's ``columns`` and exactly ``samples``."""
    return list(frame.columns) == columns and np.array_equal(frame["sample"].to_numpy(),
                                                             samples)


def requirement_events(results, requirements: dict, first: dict) -> dict:
    """The events ``first`` (bool arrays), then each margin column of ``results`` below
    its requirement somewhere (the bending and slosh modes' ratios below one; no
    crossover cannot fail), and their union ``any``."""
    r = requirements
    col = lambda name: results[name].to_numpy(dtype=float)  # noqa: E731
    with np.errstate(invalid="ignore"):
        events = {
            **first,
            "rigid_gain_low": col("rigid_gain_margin_low_db") > -r["rigid_gain_db"],
            "rigid_gain_high": col("rigid_gain_margin_high_db") < r["rigid_gain_db"],
            "rigid_phase": col("rigid_phase_margin_deg") < r["rigid_phase_deg"],
            **{name[: -len("_margin_ratio")]: col(name) < 1 for name in results.columns
               if name.endswith("_margin_ratio")},
        }
    events = {k: np.asarray(v, dtype=bool) for k, v in events.items()}
    events["any"] = np.logical_or.reduce(list(events.values()))
    return events
