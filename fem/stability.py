"""Stability classification: what an eigenvalue's growth rate says, and which branch it is.

Conventions (spec section 4): ``lambda = sigma + i omega``; an eigenvalue is unstable
when ``sigma > sigma_tol = 1e-6 omega_1`` (``omega_1`` the first elastic frequency at the
start of a sweep), flutter when also ``|omega| > omega_tol``, divergence otherwise
(:func:`classify`, the one place that decides). The ``2 n_rigid`` eigenvalues nearest
zero at the start of a sweep are the rigid-body branches; they are tracked but never
reported as elastic instabilities.

One engine serves the critical-parameter search of case files
(:func:`fem.critical.critical_parameter`) and the onset kernel of the vehicle
(:func:`fem.flight.search.onset.onset_mach`): branches are labelled at the start
(:func:`label_branches`), followed point to point (:mod:`fem.tracking`), the first
unstable point found (:func:`first_unstable`; an elastic branch already unstable at
the start gives the start itself, flagged ``at_start``), and the bracket around it
narrowed by batched bisection and a secant step (:mod:`fem.critical`).
"""

from collections.abc import Callable

import numpy as np

SIGMA_TOL = 1e-6  # relative to omega_1
OMEGA_TOL = 1e-6  # relative to omega_1: below it an unstable eigenvalue is a divergence
AMBIGUITY = 0.5  # a match is ambiguous if its distance exceeds this share of the runner-up's
COALESCENCE = 0.01  # frequency distance (relative to |lambda|) of a coalesced pair

Evaluate = Callable[[np.ndarray], np.ndarray]
"""Maps parameter values (`n_points`) to eigenvalues (`n_points x n_eig` complex)."""
BatchEvaluate = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""Maps sample rows and parameter values (both `n`) to eigenvalues (`n x n_eig`)."""


def classify(values: np.ndarray, omega1: np.ndarray | float) -> np.ndarray:
    """``"stable"``, ``"flutter"`` or ``"divergence"`` of each eigenvalue.

    ``values``: any shape, ``omega1`` broadcasts against it; returns an object
    array of the shape of ``values``.
    """
    values = np.asarray(values)
    omega1 = np.asarray(omega1, dtype=float)
    unstable = values.real > SIGMA_TOL * omega1
    oscillating = np.abs(values.imag) > OMEGA_TOL * omega1
    kind = np.where(oscillating, "flutter", "divergence")
    return np.where(unstable, kind, "stable").astype(object)


def instability_type(value: complex, omega1: float) -> str:
    """:func:`classify` of one eigenvalue."""
    return str(classify(np.array([value]), omega1)[0])


def rigid_mask(values: np.ndarray, n_rigid: int) -> np.ndarray:
    """Boolean `n_eig` mask of the ``2 n_rigid`` eigenvalues nearest zero."""
    mask = np.zeros(values.shape[-1], dtype=bool)
    mask[np.argsort(np.abs(values), kind="stable")[: 2 * n_rigid]] = True
    return mask


def label_branches(values: np.ndarray, n_rigid: int) -> tuple[np.ndarray, np.ndarray, float]:
    """Rigid mask, bending mode number (0 for rigid) and ``omega_1`` at a sweep's start.

    ``values``: `n_eig`; elastic pairs are numbered by modulus.
    """
    rigid = rigid_mask(values, n_rigid)
    elastic = np.flatnonzero(~rigid)
    mode = np.zeros(values.size, dtype=int)
    ranked = elastic[np.argsort(np.abs(values[elastic]), kind="stable")]
    mode[ranked] = np.arange(ranked.size) // 2 + 1
    omega1 = float(np.abs(values[ranked[0]])) if ranked.size else 1.0
    return rigid, mode, omega1


def lowest_elastic(mode: np.ndarray, rigid: np.ndarray, watch: int | None) -> np.ndarray:
    """Mask of the elastic branches of mode number ``<= watch`` (all with ``None``).

    These are the branches whose identity a sweep must keep. (Among the rigid branches,
    which scatter around zero, an exchange does not matter; a rigid-elastic one shows as
    an ambiguous match of the elastic branch.)
    """
    return ~rigid & ((watch is None) | (mode <= (watch or 0)))


def first_unstable(sigma: np.ndarray, elastic: np.ndarray, sigma_tol: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """First point and branch at which an elastic branch is unstable, per sample.

    ``sigma``: `n x n_points x n_eig` real parts of tracked branches; ``elastic``:
    `n x n_eig`; ``sigma_tol``: `n`. Returns ``(point, branch)``, both `n` int, -1
    where none is (the branch: the most unstable one at that point).
    """
    unstable = elastic[:, None, :] & (sigma > np.asarray(sigma_tol)[:, None, None])
    anywhere = unstable.any(axis=2)
    found = anywhere.any(axis=1)
    point = np.where(found, anywhere.argmax(axis=1), -1)
    at = np.clip(point, 0, None)
    worst = np.where(unstable[np.arange(len(point)), at], sigma[np.arange(len(point)), at],
                     -np.inf).argmax(axis=1)
    return point, np.where(found, worst, -1)


def reported_mode(values: np.ndarray, branch: int, mode: np.ndarray,
                  watched: np.ndarray) -> int:
    """Mode number to report for the unstable ``branch`` of ``values`` (`n_eig`).

    At a coalescence flutter the two branches share one frequency, and which of them
    carries the growing eigenvalue is decided by round-off; then the lower of their
    mode numbers is reported. Coalesced: a ``watched`` branch whose ``|omega|`` is
    within :data:`COALESCENCE` of ``|lambda|`` of the unstable one.
    """
    return int(mode[coalesced(values, branch, watched)].min())


def coalesced(values: np.ndarray, branch: int, watched: np.ndarray) -> np.ndarray:
    """Mask (`n_eig`) of ``branch`` and the ``watched`` branches coalesced with it.

    Coalesced: ``|omega|`` within :data:`COALESCENCE` of ``|lambda|`` of its own.
    """
    lam = values[branch]
    near = watched & (np.abs(np.abs(values.imag) - abs(lam.imag)) <= COALESCENCE * abs(lam))
    near[branch] = True
    return near


