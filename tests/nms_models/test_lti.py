"""Exact discretisation, delay lines and the smooth step."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from nms_models.lti import DelayLine, LinearSystem, RampHoldDiscretisation, smooth_transition


def test_ramp_hold_step_is_exact_for_a_ramp_input():
    A = np.array([[0.0, 1.0], [-400.0, -4.0]])
    sys = LinearSystem(A, np.array([[0.0], [1.0]]), np.eye(2), np.zeros((2, 1)))
    h, u0, du = 0.01, 0.3, 5.0
    x1 = RampHoldDiscretisation(sys, h).advance([0.1, -0.2, u0, du])[:2]
    ref = solve_ivp(lambda t, x: A @ x + np.array([0.0, u0 + du * t]), (0, h), [0.1, -0.2],
                    rtol=1e-12, atol=1e-14).y[:, -1]
    assert x1 == pytest.approx(ref, rel=1e-9, abs=1e-12)


def test_delay_line_reproduces_a_delayed_ramp_between_samples():
    h, tau = 1e-3, 0.0284                          # the spinal delay: not a multiple of h
    line = DelayLine(tau, h)
    for k in range(100):
        now, later = line.push(2.0 * k * h)        # y(t) = 2 t
    t_k = 99 * h
    assert now == pytest.approx(2.0 * (t_k - tau), rel=1e-12)
    assert later == pytest.approx(2.0 * (t_k + h - tau), rel=1e-12)


def test_delay_line_shorter_than_the_step_extrapolates():
    line = DelayLine(0.0004, 1e-3)
    for k in range(5):
        now, later = line.push(float(k))
    assert now == pytest.approx(4.0 - 0.4)
    assert later == pytest.approx(4.0 + 0.6)


def test_delay_line_holds_the_initial_value_before_its_history():
    line = DelayLine(0.5, 1e-3, initial=0.0)
    assert line.push(1.0) == (0.0, 0.0)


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


def test_advance_gives_the_states_and_the_outputs_at_the_step_end_from_one_product():
    """advance([x_k, u_k, du]) = [x_k+1, C x_k+1 + D (u_k + h du), extra rows]: the fused rows
    against the step and the output equation evaluated separately."""
    rng = np.random.default_rng(3)
    A = np.array([[0.0, 1.0, 0.0], [-400.0, -4.0, 2.0], [0.0, 0.0, -30.0]])
    B, C, D = rng.normal(size=(3, 2)), rng.normal(size=(4, 3)), rng.normal(size=(4, 2))
    sys = LinearSystem(A, B, C, D)
    h = 2e-3
    extra = rng.normal(size=(2, 7))
    disc = RampHoldDiscretisation(sys, h, extra)
    x, u, du = rng.normal(size=3), rng.normal(size=2), rng.normal(size=2)
    r = disc.advance(np.concatenate([x, u, du]))
    x1 = disc.Phi @ x + disc.Gamma0 @ u + disc.Gamma1 @ du
    assert r[:3] == pytest.approx(x1, rel=1e-13, abs=1e-15)
    assert r[3:7] == pytest.approx(C @ x1 + D @ (u + h * du), rel=1e-12, abs=1e-14)
    assert r[7:] == pytest.approx(extra @ np.concatenate([x, u, du]), rel=1e-13)
    # in place: the same product, the states written back into the vector, the rest returned
    vector = np.concatenate([x, u, du])
    rest = disc.advance_in_place(vector)
    assert rest == r[3:] and vector[:3].tolist() == r[:3]
    assert vector[3:].tolist() == np.concatenate([u, du]).tolist()


def test_step_matrices_are_cached_per_system_and_step_with_the_values_computed_anew():
    """A change of step returns to cached matrices (an adaptive master changes it often); the
    cache is keyed on the matrices' values, so an equal system built anew (a restored FMU
    state is a deep copy) finds them, and another step or system does not."""
    A = np.array([[0.0, 1.0], [-400.0, -4.0]])
    sys = LinearSystem(A, np.array([[0.0], [1.0]]), np.eye(2), np.zeros((2, 1)))
    first = RampHoldDiscretisation.matrices(sys, 1e-3)
    copy = LinearSystem(A.copy(), sys.B.copy(), sys.C, sys.D)
    assert RampHoldDiscretisation.matrices(copy, 1e-3) is first
    fresh = RampHoldDiscretisation._exact_step(sys, 1e-3)
    assert all(np.array_equal(a, b) for a, b in zip(first, fresh))
    assert RampHoldDiscretisation.matrices(sys, 2e-3) is not first
    stiffer = LinearSystem(A * 2.0, sys.B, sys.C, sys.D)
    assert not np.array_equal(RampHoldDiscretisation.matrices(stiffer, 1e-3)[0], first[0])


@pytest.mark.parametrize("h_new", [0.5e-3, 2e-3, 4e-3])
def test_a_resampled_delay_line_continues_a_delayed_ramp(h_new):
    """A change of step resamples the history: a ramp (linear interpolation is exact for it)
    continues at the new step as if it had been sampled at it, delayed by the same time."""
    h, tau = 1e-3, 0.0284
    line = DelayLine(tau, h)
    for k in range(100):
        line.push(2.0 * k * h)                     # y(t) = 2 t, t_k = k h
    line = line.resampled(h_new)
    t = 99 * h
    for _ in range(20):
        t += h_new
        now, later = line.push(2.0 * t)
    assert now == pytest.approx(2.0 * (t - tau), rel=1e-12)
    assert later == pytest.approx(2.0 * (t + h_new - tau), rel=1e-12)
