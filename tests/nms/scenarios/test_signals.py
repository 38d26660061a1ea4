"""The input shapes (cosim/nms/scenarios/signals.py) against their closed forms."""

import pytest

from cosim.nms.scenarios.signals import make_shape


def test_smooth_step_starts_ends_and_passes_half_way_at_its_middle():
    f = make_shape("smooth_step", {"start": 1.0, "duration": 0.5, "amplitude": 2.0})
    assert (f(0.9), f(1.25), f(1.5), f(9.0)) == (0.0, pytest.approx(1.0, abs=1e-12), 2.0, 2.0)


def test_pulse_has_its_plateau_between_the_edges_and_is_zero_outside():
    f = make_shape("pulse", {"start": 1.0, "duration": 1.0, "edge": 0.1, "amplitude": 5000.0})
    assert f(0.99) == 0.0 and f(2.01) == 0.0
    assert f(1.1) == 5000.0 and f(1.5) == 5000.0 and f(1.9) == 5000.0
    assert f(1.05) == pytest.approx(2500.0) and f(1.95) == pytest.approx(2500.0)


def test_sine_is_windowed_and_table_interpolates_linearly():
    s = make_shape("sine", {"start": 1.0, "stop": 3.0, "frequency": 8.0, "amplitude": 2.0})
    assert s(0.5) == 0.0 and s(3.5) == 0.0
    assert s(1.0 + 1 / 32) == pytest.approx(2.0) and s(1.0 + 3 / 32) == pytest.approx(-2.0)
    t = make_shape("table", {"time": [0.0, 1.0, 3.0], "value": [0.0, 2.0, -2.0]})
    assert (t(0.5), t(2.0), t(5.0)) == (pytest.approx(1.0), pytest.approx(0.0), -2.0)
    assert make_shape("constant", {"amplitude": 0.3})(123.0) == 0.3
