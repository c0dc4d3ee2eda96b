"""Case files solved in a reduced stationary-mode basis (``lvstab eig --reduced K``)."""

import numpy as np
import pytest

from fem.case import Case
from fem.stability import rigid_mask
from lvstab.errors import InputError

# a free-free beam under a follower thrust, its axial force, axial speed and damping:
# every kind of term the correction has to carry (mass, gyroscopic, non-symmetric)
MOVING = {
    "beam": {"p": 3, "segments": [{"length": 1.0, "elements": 24, "EI": 1.0, "rhoA": 1.0,
                                   "rhoI": 1e-4}]},
    "loads": {"axial_force": {"nose": 0.0, "tail": 20.0}, "follower": {"nose": 0.0, "tail": 20.0},
              "speed": 6.0},
    "damping": {"zeta": 0.01},
    "output": {"nondimensional": True},
}


def test_reduced_case_corrects_towards_the_full_model():
    """The plain Galerkin values of the first k stationary modes, the corrected ones and
    the estimate against the full model: the estimate is the size of the correction, so
    it must be close to the true error of the plain value (within 25 %, as for the
    vehicle-like beams of test_eigen) and the corrected value must be at least 4 times
    closer, for the six lowest elastic eigenvalues; the rigid-body ones carry none."""
    case = Case.from_dict(MOVING)
    full = case.eigenvalues()
    solution = case.reduced(12)
    plain, corrected = solution.values[0].numpy(), solution.corrected[0].numpy()
    error = solution.error[0].numpy()
    rigid = rigid_mask(plain, case.mesh.n_rigid)
    assert np.all(np.isnan(error[rigid]))
    elastic = [j for j in np.argsort(np.abs(plain), kind="stable")
               if not rigid[j] and plain[j].imag >= 0][:6]
    nearest = np.array([full[np.argmin(np.abs(full - plain[j]))] for j in elastic])
    actual = np.abs(plain[elastic] - nearest) / np.abs(nearest)
    after = np.abs(corrected[elastic] - nearest) / np.abs(nearest)
    assert actual.min() > 1e-9  # a truncation error well above round-off to correct
    # as tests/fem/test_eigen.py: the estimate within 4 % measured, the correction removing
    # >= 96 %; required 25 % and 75 %
    np.testing.assert_allclose(error[elastic], actual, rtol=0.25)
    assert np.all(after <= 0.25 * actual)


@pytest.mark.parametrize("k", [0, 50])
def test_reduced_case_rejects_k_outside_the_model(k):
    with pytest.raises(InputError, match=r"--reduced: expected a number of modes in 1\.\.49"):
        Case.from_dict(MOVING).reduced(k)
