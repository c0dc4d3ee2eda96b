import numpy as np
import pytest
from scipy.optimize import brentq

from fem import validation
from fem.validation import references


def test_free_free_reference_roots_solve_the_frequency_equation():
    for value in references()["free_free"]["values"]:
        b = np.sqrt(value)
        root = brentq(lambda t: np.cos(t) * np.cosh(t) - 1, b - 0.1, b + 0.1, xtol=1e-14)
        assert value == pytest.approx(root**2, rel=1e-11)


@pytest.mark.parametrize("case", ["free_free", "table1", "coalescence", "beck", "moving_beam",
                                  "euler", "h_rate", "p_versus_h"])
def test_validation_case_passes(case):
    results = getattr(validation, case)()
    results = results if isinstance(results, list) else [results]
    for r in results:
        assert r.passed, r


def test_h_convergence_slope_is_four():
    """The measured slope of log(error) vs log(h), not just a value at one mesh."""
    elements = [16, 32, 64, 128]
    _, errors = validation.convergence_errors(elements, [3])
    slopes = -np.diff(np.log(errors)) / np.diff(np.log(elements))
    assert np.all(np.abs(slopes - 4) < 0.1)
    assert np.all(np.diff(slopes) > 0)  # approaching 4 from the pre-asymptotic side


def test_p_refinement_beats_h_refinement_per_dof():
    hd, he = validation.convergence_errors([4, 8, 16], [3])
    pd, pe = validation.convergence_errors([4], [3, 4, 5, 6, 7])
    assert np.all(np.diff(np.log(pe)) < 0)
    h_slope = np.polyfit(np.log(hd), np.log(he), 1)[0]
    p_slope = np.polyfit(np.log(pd), np.log(pe), 1)[0]
    assert p_slope < h_slope < 0
    assert pd[2] == hd[1] == 18 and pe[2] < he[1]  # equal dofs: p = 5 on 4 elements wins


def test_coalescence_is_converged_in_p():
    """Independent of the 4-digit paper value: p = 5 and p = 8 agree to 1e-6."""
    q5 = validation.critical(validation.unit_beam(20, p=5, **validation.THRUST), "load", 100, 120)
    q8 = validation.critical(validation.unit_beam(20, p=8, **validation.THRUST), "load", 100, 120)
    assert q5 == pytest.approx(q8, rel=1e-6)
