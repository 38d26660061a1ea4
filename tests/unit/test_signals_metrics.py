"""Experiment input shapes and the cost arithmetic, on signals with known answers."""
import math

import numpy as np
import pytest

from cosim.nms.results.metrics import cocontraction_time_factor, compute, normalised
from cosim.nms.scenarios.signals import make_shape
from nms_models.road import straight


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


def test_cocontraction_time_factor_is_the_fraction_of_increasing_abs_torque():
    T = np.array([0.0, 1.0, 2.0, 1.0, -3.0, -1.0])       # |T|: 0 1 2 1 3 1 -> up, up, down, up, down
    assert cocontraction_time_factor(T) == pytest.approx(3 / 5)


def table(n=101, y=0.1, T_brain=2.0, T_reflex=1.0, T_muscle=3.0, T_cc=0.5):
    t = np.linspace(0, 1, n)
    one = np.ones(n)
    return {"time": t, "vehicle.X": 20 * t, "vehicle.Y": y * one, "vehicle.ay": 0.981 * np.sin(2 * math.pi * t),
            "driver.T_hand": np.sin(2 * math.pi * t), "steering.sw_angle": 0.2 * t,
            "driver.limiter_clip_count": 0 * one, "driver.T_brain": T_brain * one, "driver.T_reflex": T_reflex * one,
            "driver.T_muscle": T_muscle * one, "driver.T_cocontraction": T_cc * one}


def test_costs_are_eq_22_to_25_on_constant_signals():
    road, _ = straight()
    m = compute(table(), road, "ok", 0.5)
    assert m["J_P"] == pytest.approx(0.01)                               # (0.1 m)^2
    assert m["J_MW"] == pytest.approx(9.0)                               # (2 + 1)^2
    assert m["J_PW"] == pytest.approx((3.0 + 0.5 * 0.5) ** 2)           # (T_m + e T_cc)^2, e = 0.5
    assert m["max_abs_ay_g"] == pytest.approx(0.1, rel=1e-3) and m["max_abs_lateral_error_m"] == pytest.approx(0.1)
    assert "J_P" not in compute(table(), road, "uncontrollable", 0.5)     # no cost for such a run


def test_normalised_costs_use_the_reference_runs_e_for_both_pw():
    road, _ = straight()
    ref = compute(table(), road, "ok", 1.0)
    assert normalised(ref, ref) == {"P": 1.0, "MW": 1.0, "PW": 1.0, "TOT": 3.0}
    run = compute(table(y=0.2, T_brain=5.0, T_muscle=1.0), road, "ok", 0.0)     # its own e = 0 is ignored
    n = normalised(run, ref)
    assert n["P"] == pytest.approx(4.0) and n["MW"] == pytest.approx(36 / 9)
    assert n["PW"] == pytest.approx((1.0 + 0.5) ** 2 / (3.0 + 0.5) ** 2)       # both with the reference's e = 1
    assert n["TOT"] == pytest.approx(n["P"] + n["MW"] + n["PW"])
