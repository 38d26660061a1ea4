"""Exact discretisation, delay lines and the smooth step."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from nms_models.lti import DelayLine, LinearSystem, RampHoldDiscretisation, smooth_transition


def test_ramp_hold_step_is_exact_for_a_ramp_input():
    A = np.array([[0.0, 1.0], [-400.0, -4.0]])
    sys = LinearSystem(A, np.array([[0.0], [1.0]]), np.eye(2), np.zeros((2, 1)))
    h, u0, du = 0.01, 0.3, 5.0
    x1 = RampHoldDiscretisation(sys, h).step(np.array([0.1, -0.2]), (u0,), (du,))
    ref = solve_ivp(lambda t, x: A @ x + np.array([0.0, u0 + du * t]), (0, h), [0.1, -0.2],
                    rtol=1e-12, atol=1e-14).y[:, -1]
    assert x1 == pytest.approx(ref, rel=1e-9, abs=1e-12)


def test_delay_line_reproduces_a_delayed_ramp_between_samples():
    h, tau = 1e-3, 0.0284                          # the spinal delay: not a multiple of h
    line = DelayLine(tau, h)
    for k in range(100):
        line.push(2.0 * k * h)                     # y(t) = 2 t
    t_k = 99 * h
    assert line.now() == pytest.approx(2.0 * (t_k - tau), rel=1e-12)
    assert line.next() == pytest.approx(2.0 * (t_k + h - tau), rel=1e-12)


def test_delay_line_shorter_than_the_step_extrapolates():
    line = DelayLine(0.0004, 1e-3)
    for k in range(5):
        line.push(float(k))
    assert line.now() == pytest.approx(4.0 - 0.4)
    assert line.next() == pytest.approx(4.0 + 0.6)


def test_delay_line_holds_the_initial_value_before_its_history():
    line = DelayLine(0.5, 1e-3, initial=0.0)
    line.push(1.0)
    assert line.now() == 0.0


def test_smooth_transition_is_a_c3_step():
    """0 before, 1 after, monotonic, point-symmetric about (1/2, 1/2), and its first three
    derivatives vanish at both ends (finite differences of the function itself)."""
    s = np.linspace(0.0, 1.0, 201)
    y = np.array([smooth_transition(x) for x in s])
    assert smooth_transition(-0.3) == 0.0 and smooth_transition(1.3) == 1.0
    assert np.all(np.diff(y) > 0)
    assert y == pytest.approx(1.0 - y[::-1], abs=1e-14)
    d = 1e-3
    for end, side in ((0.0, 1.0), (1.0, -1.0)):
        f = [smooth_transition(end + side * k * d) for k in range(5)]
        # one-sided differences of orders 1..3 scale as d^(4-n) for a C3 start: all small
        d1, d2, d3 = (f[1] - f[0]) / d, (f[2] - 2 * f[1] + f[0]) / d**2, (f[3] - 3 * f[2] + 3 * f[1] - f[0]) / d**3
        assert abs(d1) < 1e-6 and abs(d2) < 1e-3 and abs(d3) < 5.0   # a C2 quintic step: d3 = 60
    # and the 4th derivative does not vanish: 24 * 35 at s = 0
    f = [smooth_transition(k * d) for k in range(5)]
    d4 = (f[4] - 4 * f[3] + 6 * f[2] - 4 * f[1] + f[0]) / d**4
    assert d4 == pytest.approx(24 * 35, rel=0.05)
