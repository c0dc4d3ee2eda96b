"""The questions answered on top of campaigns: rare events by FORM, SORM, importance and
subset sampling and ``auto`` on the FE model (``rare_events``), the stiffness learned
from a modal test (``calibration``), the surrogate's jobs (``surrogate_jobs``:
training from a campaign directory, refinement, its reliability estimate), and design
under uncertainty (``design``, ``design_spec``, ``design_run``: the loop that meets its
requirements with the highest probability).

A study imports campaigns (and ``fem``, ``uq``, ``surrogates``), never a report, an
interface or the CLI: a page is drawn from a study's result, not inside it.
"""
