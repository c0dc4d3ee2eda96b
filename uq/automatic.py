"""``method="auto"``: a small failure probability that looks for every failure region.

It looks before it trusts one design point.

1. **Design points**: FORM on each component when the limit state's components are
   known (``g = min_k g_k``), else FORM searches from the origin and from spread
   starting points (:mod:`uq.design_points`), merged by direction.
2. **Mixture importance sampling** over all of them (:mod:`uq.mixture`).
3. **The check**: an independent subset simulation; its failure samples that lie far
   from every design point (not reaching :data:`COVERED_SHARE` of any point's ``beta``
   along its direction), or an interval disjoint from the mixture's, mean a region not
   covered.
4. **Widening**: FORM searches started from the uncovered failure samples add their
   design points and the mixture is sampled again; if the check still fails, the
   answer is cross-entropy importance sampling with a mixture started at all the
   points and the subset samples (an adaptive method, no design point assumed).

The result says which design points and which check it used (``details``); it never
returns an interval built from one design point without the check.
"""

import numpy as np
from scipy import stats

from uq.design_points import component_design_points, distinct, search_design_points, system_form
from uq.form import Form, form
from uq.mixture import cross_entropy, mixture_importance_sampling
from uq.rare_events import Estimate, LimitState, NotConverged, lognormal_interval
from uq.simulation import subset_simulation

COVERED_SHARE = 0.7  # a failure sample reaching this share of a design point's beta along
# its direction is that point's region


def uncovered(failing: np.ndarray, points: list[np.ndarray]) -> np.ndarray:
    """The rows of ``failing`` (`m x d`) no design point covers.

    A design point ``u*`` (``beta = |u*|``, ``alpha = u* / beta``) covers a failure
    sample ``u`` when ``alpha . u >= COVERED_SHARE beta``: the sample lies beyond most
    of the way to the point's tangent plane, in its half space (a failure region
    curved around one point stays covered; a region in another direction does not).
    """
    failing = np.atleast_2d(failing)
    if failing.size == 0:
        return failing.reshape(0, -1)
    if not points:
        return failing
    P = np.stack(points)
    beta = np.linalg.norm(P, axis=1)
    reach = (failing @ (P / beta[:, None]).T) / beta[None]
    return failing[reach.max(axis=1) < COVERED_SHARE]


def _overlap(a: tuple[float, float], b: tuple[float, float]) -> bool:
    return a[0] <= b[1] and b[0] <= a[1]


def auto(g: LimitState, *, components: list[LimitState] | None = None, budget: int = 4000,
         seed: int = 0, component_forms: list[Form | None] | None = None) -> Estimate:
    """The failure probability of ``g`` by design points, a mixture and a check.

    See :mod:`uq.automatic`; within about ``budget`` limit-state calls (the design point
    searches' own excepted when ``components`` are given). ``component_forms``: the
    components' FORM results found already (``None`` where a search did not converge),
    used instead of searching again.
    """
    rng = np.random.default_rng(seed)
    calls0 = g.calls
    search_calls = max(50, budget // 20)  # one FORM search; all of them: a quarter
    if components is not None or component_forms is not None:
        if component_forms is None:
            component_forms = component_design_points(components, max_calls=search_calls)
        forms = distinct([f for f in component_forms if f is not None and f.beta > 0])
        source = "FORM on each component"
    else:
        forms = search_design_points(g, max_calls=search_calls, total_calls=budget // 4,
                                     seed=int(rng.integers(2**31)))
        source = "FORM from the origin and spread starts"
    # the check: about a quarter (four to five levels of budget / 16)
    check = subset_simulation(g, samples=max(200, budget // 16), seed=int(rng.integers(2**31)))
    failing = check.details.get("_failing", np.zeros((0, g.dimension)))
    details = {"design_point_source": source,
               "check": {"method": "subset", "p_failure": check.p_failure,
                         "ci": list(check.ci), "calls": check.calls}}
    used = "mixture-is"
    estimate = None
    for attempt in range(2):
        points = [f.design_point for f in forms]
        if points:  # half the budget; a second round after widening, a quarter
            estimate = mixture_importance_sampling(
                g, np.stack(points), budget=budget // (2 + 2 * attempt),
                seed=int(rng.integers(2**31)))
        far = uncovered(failing, points)
        agrees = estimate is not None and _overlap(estimate.ci, check.ci)
        details["check"][f"uncovered_failures_{attempt}"] = int(far.shape[0])
        details["check"][f"intervals_overlap_{attempt}"] = bool(agrees)
        if points and far.shape[0] == 0 and agrees:
            break
        if attempt == 0:  # widen: design points from the failures nobody covers
            starts = far if far.shape[0] else failing
            starts = starts[rng.permutation(starts.shape[0])[:4]]
            more, widen0 = [], g.calls
            for start in starts:
                if g.calls - widen0 >= budget // 8:
                    break
                try:
                    more.append(form(g, start=start, max_calls=search_calls))
                except NotConverged:
                    continue
            forms = distinct([*forms, *[f for f in more if f.beta > 0]])
            details["widened"] = True
    else:  # still not covered: the adaptive method, no design point assumed
        centres = np.concatenate([np.stack([f.design_point for f in forms])
                                  if forms else np.zeros((0, g.dimension)),
                                  failing[:8]])
        estimate = cross_entropy(g, centres=centres if centres.size else None,
                                 samples=max(200, budget // 16), budget=budget // 4,
                                 seed=int(rng.integers(2**31)))
        used = "cross-entropy"
    details |= {"used": used, "design_points": [
        {"u": f.design_point.tolist(), "beta": f.beta} for f in forms]}
    if forms:
        details["system_form"] = system_form(forms[:8]).as_dict()
    details |= {k: v for k, v in estimate.details.items() if not k.startswith("_")}
    p, cov = estimate.p_failure, estimate.cov
    return Estimate("auto", p, lognormal_interval(p, cov) if cov is not None else estimate.ci,
                    cov, float(-stats.norm.ppf(p)) if 0 < p < 1 else None,
                    forms[0].design_point if forms else None, g.calls - calls0, details)
