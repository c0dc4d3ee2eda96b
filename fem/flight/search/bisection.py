"""Stage 3 of the onset search: the march's brackets narrowed and located.

Every bracket (each sample's onset, each branch's own) is bisected together with the
march's solver to ``tol`` Mach, then a secant step locates the crossing inside
(:func:`locate_onsets`).
"""

from typing import TYPE_CHECKING

from fem.critical import Bracket, bisect, critical_column, locate

if TYPE_CHECKING:
    from fem.flight.search.march import March


def locate_onsets(march: "March", brackets: list[Bracket], branch_brackets: list[Bracket],
                  tol: float) -> None:
    """Stage 3: every bracket of the march (each sample's onset, and with per-branch
    onsets each branch's) bisected together to ``tol`` Mach with the march's own solver
    (:func:`fem.critical.bisect`), then each sample's onset located by a secant step
    in its narrowed bracket (:func:`fem.critical.locate`) and written into
    ``march.result``: Mach, type, branch, frequency, ``at_start``, the final width, and
    for a closed loop the branch by what it is at the sweep's start."""
    bisect(march.evaluate, brackets + branch_brackets, tol)
    result, solver = march.result, march.solver
    for b in brackets:  # the secant step in each narrowed bracket
        c = locate(b)
        i = b.row
        result["mach"][i], result["type"][i], result["branch"][i] = c.value, c.type, c.branch
        result["frequency"][i], result["at_start"][i] = c.frequency, c.at_start
        result["censored"][i] = False
        result["width"][i] = 0.0 if c.at_start else c.bracket[1] - c.bracket[0]
        if solver.loop is not None:  # the branch by what it is at the sweep's start
            result["loop_branch"][i] = solver.branch_label(
                march.p, march.trajectory, i, float(march.grid[i, 0]),
                complex(march.first[i, critical_column(b)]))
