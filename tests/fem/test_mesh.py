"""The mesh's readers of the deflection and the slope at a station (fem.mesh.Mesh.reader,
Mesh.readers) against a polynomial the elements hold exactly, inside the beam and
past either end, where the end's section is carried on rigidly (a tank's fixed liquid
may sit beyond its bottom)."""

import numpy as np
import pytest

from fem.mesh import Mesh, Segment
from lvstab.errors import InputError

LENGTH = 12.0


def w(x):
    """A quadratic: cubic Hermite elements hold it exactly (nodal values and slopes)."""
    return 0.3 * (x - 4.0) ** 2 - 1.5 * x + 2.0


def dw(x):
    return 0.6 * (x - 4.0) - 1.5


@pytest.mark.parametrize("p", [3, 5])
def test_the_readers_are_the_polynomial_inside_and_carried_rigidly_past_the_ends(p):
    """Inside the beam the readers give ``w`` and ``w_x`` to round-off; past the tail
    ``w(L) + (x - L) w_x(L)`` and ``w_x(L)``, ahead of the nose ``w(0) + x w_x(0)``
    and ``w_x(0)`` (the end's tangent, not the polynomial, which bends away from it)."""
    mesh = Mesh((Segment(LENGTH / 2, 3, 1e6, 10.0), Segment(LENGTH / 2, 2, 2e6, 12.0)), p=p)
    full = np.zeros(mesh.n_dof_full)
    x = mesh.x_nodes
    full[: 2 * x.size : 2], full[1 : 2 * x.size : 2] = w(x), dw(x)  # no interior modes
    d = full[mesh.free]
    inside = np.array([0.0, 1.3, 6.0, 7.7, LENGTH])
    np.testing.assert_allclose(mesh.readers(inside) @ d, w(inside), atol=1e-12)
    np.testing.assert_allclose(mesh.readers(inside, 1) @ d, dw(inside), atol=1e-12)
    past = np.array([LENGTH + 0.5, LENGTH + 3.0])
    np.testing.assert_allclose(mesh.readers(past) @ d, w(LENGTH) + (past - LENGTH) * dw(LENGTH),
                               atol=1e-12)
    np.testing.assert_allclose(mesh.readers(past, 1) @ d, dw(LENGTH) + 0 * past, atol=1e-12)
    ahead = np.array([-0.4, -2.0])
    np.testing.assert_allclose(mesh.readers(ahead) @ d, w(0.0) + ahead * dw(0.0), atol=1e-12)
    assert abs(w(LENGTH + 3.0) - (w(LENGTH) + 3.0 * dw(LENGTH))) > 1.0  # a real difference
    np.testing.assert_allclose(mesh.reader(7.7) @ d, w(7.7), atol=1e-12)


def test_a_single_reader_refuses_a_station_off_the_beam():
    mesh = Mesh((Segment(LENGTH, 4, 1e6, 10.0),))
    for x in (LENGTH + 0.01, -0.01):
        with pytest.raises(InputError, match=r"station: expected a position 0\.\.12 m"):
            mesh.reader(x)
