"""Time responses of the closed attitude loop from its modal form: the step response
of the sensitivity ``S(s) = 1 / (1 + L(s))``, the attitude's answer to a disturbance
added to the attitude the sensors read (CR-826 Fig. 15's ``theta_w``: ``theta /
theta_w = S``, its Eq. 64).

``S`` has the closed-loop poles ``p_k`` (the zeros of ``1 + L``) as its poles, and at a
simple one the residue ``1 / L'(p_k)``, so with ``S(inf) = 1`` (a strictly proper loop)
the step response is::

    y(t) = S(0) + sum_k exp(p_k t) / (p_k L'(p_k))

(:func:`sensitivity_step`), ``L`` the margins' own (:class:`fem.flight.margins.Residues`)
and ``L'`` a central difference of it. ``y(0) = 1`` is the check that every pole was
counted.
"""

import numpy as np
import torch

from fem.feedback import closed_loop
from fem.flight.margins import residues

STEP = 1e-6  # relative step of the central difference of L


def sensitivity_step(m, parts, t: np.ndarray) -> dict:
    """The step response of ``S`` at times ``t`` (s) of one state (``m``, ``parts``,
    batch 1): ``{"t", "y", "final", "peak", "peak_time", "overshoot", "y0"}``
    (``overshoot``: ``peak / final - 1``; ``y0``: the sum at ``t = 0``, 1 when complete).

    Closed-loop poles where ``1 + L`` does not vanish (an unforced, unobserved mode:
    a data book's drift) are not poles of ``S`` and are left out.
    """
    r = residues(m, parts)
    values = torch.linalg.eigvals(closed_loop(m, parts.feedback()))[0].numpy()

    def L(s: np.ndarray) -> np.ndarray:
        return r(torch.as_tensor(np.asarray(s, dtype=complex)[None]))[0].numpy()

    scale = np.abs(values).max()
    with np.errstate(divide="ignore", invalid="ignore"):
        one_plus = np.abs(1 + L(values))
        poles = values[np.isfinite(one_plus) & (one_plus < 1e-6)
                       & (np.abs(values) > 1e-12 * scale)]
        h = STEP * np.maximum(np.abs(poles), 1e-3)
        slope = (L(poles + h) - L(poles - h)) / (2 * h)
        L0 = L(np.array([1e-9j]))[0]
    final = 0.0 if not np.isfinite(L0) or abs(L0) > 1e12 else float((1 / (1 + L0)).real)
    t = np.asarray(t, dtype=float)
    terms = np.exp(np.outer(t, poles)) / (poles * slope)
    y = final + terms.sum(axis=1).real
    j = int(np.argmax(y * (np.sign(final) or 1.0)))  # the extreme on the final's side
    y0 = final + float((1 / (poles * slope)).sum().real)
    return {"t": t, "y": y, "final": final, "peak": float(y[j]), "peak_time": float(t[j]),
            "overshoot": float(y[j] / final - 1) if final else None, "y0": y0}
