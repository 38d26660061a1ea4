"""The summary metrics and the costs of eq. 22-26 (cosim/nms/results/metrics.py) on signals with closed-form answers."""
import math

import numpy as np
import pytest

from cosim.nms.results.metrics import cocontraction_time_factor, compute, normalised
from nms_models.road import straight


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


def test_a_driver_following_an_imposed_angle_gets_no_path_metrics_and_no_cones():
    from nms_models.road import iso3888_1
    road, cones = iso3888_1()
    data = table() | {"vehicle.psi": np.zeros(101)}
    followed = compute(data, road, "ok", 0.5, cones=cones)
    imposed = compute(data, road, "ok", 0.5, cones=cones, follows_road=False)
    for key in ("max_abs_lateral_error_m", "J_P", "cones_struck", "iso3888_1", "iso3888_1_reason"):
        assert key in followed and key not in imposed
    assert {k: v for k, v in followed.items() if k in imposed} == imposed      # the rest unchanged
    assert math.isnan(normalised(imposed, imposed)["P"]) and normalised(imposed, imposed)["MW"] == 1.0
