"""The closed loop's time responses (fem.flight.loop.responses): the attitude command's
step against python-control's interconnection of the same plant and law, and the
step's measures against the closed form of a second-order system."""

from pathlib import Path

import control as ct
import numpy as np
import pytest
from scipy.optimize import brentq

from fem.flight.loop.responses import command_steps, step_measures

ROOT = Path(__file__).resolve().parents[2]


def first_order_plant(m, parts):
    """One state of a plant with a first-order actuator as python-control systems built
    from the numbers alone: the plant from the actuator's command to the two readings
    (the attitude sensor's, the rate gyro's), the filter chain's sections, the gains."""
    M, C, K = (X[0].numpy() for X in (m.M, m.C, m.K))
    b = parts.G[0, :, 0].numpy()
    w = float(parts.omega_a[0])
    n = M.shape[0]
    Mi = np.linalg.inv(M)
    A = np.zeros((2 * n + 1, 2 * n + 1))
    A[:n, n : 2 * n] = np.eye(n)
    A[n : 2 * n, :n], A[n : 2 * n, n : 2 * n] = -Mi @ K, -Mi @ C
    A[n : 2 * n, 2 * n] = Mi @ b
    A[2 * n, 2 * n] = -w
    B = np.zeros((2 * n + 1, 1))
    B[2 * n, 0] = w
    readings = np.zeros((2, 2 * n + 1))
    readings[0, :n] = parts.S_q[0, 0].numpy()
    readings[1, n : 2 * n] = parts.S_v[0, 1].numpy()
    chain = ct.ss([], [], [], [[1.0]])
    for section in parts.sections:
        c = [float(x[0]) for x in section]
        chain = (ct.tf2ss([c[0], c[1]], [1.0, c[2]]) if len(c) == 3 else
                 ct.tf2ss(c[:3], [1.0, c[3], c[4]])) * chain
    return ct.ss(A, B, readings, np.zeros((2, 1))), chain, parts.Ky[0].numpy()


def command_loop(m, parts):
    """The attitude command's closed loop of :func:`first_order_plant`: the law ``chain
    (K_p (theta - theta_c) + K_d q)`` (the sign of ``1 + L = 0`` of
    tests/workflows/test_design.py's loop), the loop closed by ``feedback`` with the
    command entering through the law's attitude gain."""
    plant, chain, Ky = first_order_plant(m, parts)
    law = chain * ct.ss([], [], [], [[Ky[0], Ky[1]]])
    closed = ct.feedback(plant, law, sign=1)  # u = v + law y
    return ct.ss([], [], [], [[1.0, 0.0]]) * closed * (-Ky[0] * chain)


@pytest.mark.parametrize("case", ["cr826-case-a.yaml", "cr826-case-c.yaml"])
def test_the_command_step_is_python_controls_of_the_same_loop(case):
    """CR-826's cases A and C at their first flight point: the attitude the sensor reads
    after a unit command is python-control's step response of the loop built from the
    numbers (both exact for a held input: to round-off, 1e-9 of the command)."""
    from fem.flight.databook.plant import load_book

    book = load_book(ROOT / "docs/examples" / case)
    m, parts = book.loop_parts(book.points[:1])
    t = np.arange(0, 3.0 + 1e-9, 0.005)
    ours = command_steps(m, parts, t)
    ref = ct.step_response(command_loop(m, parts), T=t)
    assert np.abs(ours["y"][0] - np.asarray(ref.outputs).reshape(-1)).max() < 1e-9
    assert np.abs(ours["y"][0]).max() > 0.1  # the command moved the vehicle


def test_the_steps_measures_are_a_second_order_systems_closed_form():
    """``y = 1 - exp(-z w t) (cos w_d t + z / sqrt(1 - z^2) sin w_d t)``: the overshoot
    ``exp(-pi z / sqrt(1 - z^2))`` and the 10-90 % rise time from the roots of ``y``
    (brentq); on 1 ms steps the linear interpolation is good to (dt w)^2 relative."""
    w, t = 6.0, np.arange(0, 6.0 + 1e-9, 0.001)
    zetas = np.array([0.2, 0.5, 0.8])

    def y(z, s):
        wd = w * np.sqrt(1 - z * z)
        return 1 - np.exp(-z * w * s) * (np.cos(wd * s) + z / np.sqrt(1 - z * z)
                                         * np.sin(wd * s))

    got = step_measures(t, np.stack([y(z, t) for z in zetas]))
    for i, z in enumerate(zetas):
        assert got["overshoot"][i] == pytest.approx(np.exp(-np.pi * z / np.sqrt(1 - z * z)),
                                                    abs=1e-5)
        peak = np.pi / (w * np.sqrt(1 - z * z))
        rise = (brentq(lambda s, z=z: y(z, s) - 0.9, 0, peak)
                - brentq(lambda s, z=z: y(z, s) - 0.1, 0, peak))
        assert got["rise_time"][i] == pytest.approx(rise, rel=(1e-3 * w) ** 2 * 10)
    never = step_measures(t, 0.5 * np.stack([y(0.8, t)]))  # never reaches the command
    assert never["rise_time"][0] == np.inf and never["overshoot"][0] == 0.0
    diverged = step_measures(t, np.full((1, t.size), np.nan))
    assert diverged["overshoot"][0] == np.inf and diverged["rise_time"][0] == np.inf
