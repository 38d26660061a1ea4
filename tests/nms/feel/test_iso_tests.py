"""The ISO steering-feel scenarios end to end (cosim/nms/feel/iso_tests.py on feel.py, whose
analysis is tested on synthetic signals in tests/nms/feel/test_analyses.py): each runs, finds its
input amplitude, and gives metrics that agree with the bicycle's closed forms where the
steering system adds nothing; Table 2 and the typical car against the published ranges."""
from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.nms import scenarios as scenario
from cosim.nms.feel.analyses import PUBLISHED_RANGES
from nms_models.parameter_sets import PARAMETER_SETS
from nms_models.parameters import STEERING, VEHICLE

G = 9.80665
TYPICAL = 'scenario.parameter_set="typical_car"'
PUBLISHED = {k: (lo, hi) for k, (lo, hi, _, _) in PUBLISHED_RANGES.items()}


def bicycle(overrides=None):
    v = {k: p.value for k, p in VEHICLE.items()} | (overrides or {})
    L = v["a"] + v["b"]
    K = v["m"] * (v["b"] * v["C_r"] - v["a"] * v["C_f"]) / (L * v["C_f"] * v["C_r"])   # rad / (m/s2)
    return v, L, K


def steady_yaw_gain_per_sw(vx, overrides=None, i_sw=STEERING["i_sw"].value):
    _, L, K = bicycle(overrides)
    return vx / (L + K * vx ** 2) / i_sw


@pytest.mark.slow
def test_weave_finds_its_amplitude_and_places_table2_and_the_typical_car(run_scenario):
    table2, _, _ = run_scenario("weave_100", output_interval=0.01)
    typical, _, _ = run_scenario("weave_100", sets=(TYPICAL,), output_interval=0.01)
    for s in (table2, typical):
        assert s["status"] == "ok" and "analysis_error" not in s
        cal = s["calibration"][0]
        assert cal["target_ay"] == pytest.approx(0.2 * G) and abs(cal["runs"][-1]["ay"] / cal["target_ay"] - 1) <= 0.005
        assert s["metrics"]["ay_amplitude_g"] == pytest.approx(0.2, rel=0.005)
        assert s["inputs"][0]["fields"]["amplitude"] == cal["amplitude"]        # the run used what was found
    m2, mt = table2["metrics"], typical["metrics"]
    # the bicycle's ay response at 0.2 Hz, G = |G| e^(j phi) per road-wheel angle: on the ellipse
    # sw = S sin(wt), ay = |G| S / i_sw sin(wt + phi) the slope day/dsw where ay crosses 0 is
    # |G| / (i_sw cos phi); Table 2's car lags by 41 deg there, far from quasi-steady
    from nms_models.vehicle import BicycleVehicle
    A, B, C, D = BicycleVehicle.from_parameters({"vx": 100 / 3.6}).lateral_state_space()
    w = 2 * math.pi * 0.2
    g_ay = (C @ np.linalg.solve(1j * w * np.eye(2) - A, B) + D)[1, 0]
    expected = abs(g_ay) / (STEERING["i_sw"].value * math.cos(np.angle(g_ay))) / G * math.radians(100)
    # the steering column's compliance and the wheel's inertia, absent from the bicycle: 0.5 %
    assert m2["steering_sensitivity_g_per_100deg"] == pytest.approx(expected, rel=0.01)
    for metric, (lo, hi) in PUBLISHED.items():
        assert lo <= mt[metric] <= hi, (metric, mt[metric])
    assert m2["torque_gradient_at_0g_Nm_per_g"] < PUBLISHED["torque_gradient_at_0g_Nm_per_g"][0]
    assert m2["torque_at_0g_Nm"] < PUBLISHED["torque_at_0g_Nm"][0]
    assert m2["steering_sensitivity_g_per_100deg"] > PUBLISHED["steering_sensitivity_g_per_100deg"][1]


@pytest.mark.slow
def test_the_nms_driver_follows_the_weave(run_scenario):
    robot, _, _ = run_scenario("weave_100", output_interval=0.01)
    driver, table, _ = run_scenario("weave_100_driver", output_interval=0.01)
    assert driver["status"] == "ok" and driver["metrics"]["limiter_clipped_samples"] == 0
    # the same car at the same 0.2 g: the same steering sensitivity, whoever steers
    assert driver["metrics"]["steering_sensitivity_g_per_100deg"] == pytest.approx(
        robot["metrics"]["steering_sensitivity_g_per_100deg"], rel=0.03)
    assert np.all(np.isfinite(table["driver.T_hand"]))


@pytest.mark.slow
@pytest.mark.parametrize("name", ["step_steer_80", "step_steer_80_driver"])
def test_step_steer_gain_is_the_bicycles(name, run_scenario):
    s, table, _ = run_scenario(name)
    assert s["status"] == "ok", s.get("message")
    m = s["metrics"]
    assert m["steady_ay_g"] * G == pytest.approx(4.0, rel=0.005)                    # the amplitude found
    # the bicycle's steady gain, less the column's twist: the steady hand torque T = Fyf / (e r_swr)
    # with Fyf = m ay b / L twists the torsion bar by T / k_s, which the road wheels do not see
    v, L, K = bicycle()
    vx, ay = 80 / 3.6, m["steady_ay_g"] * G
    st = {k: p.value for k, p in STEERING.items()}
    delta = ay / (vx * vx / (L + K * vx ** 2))
    twist = v["m"] * ay * v["b"] / L / (st["e"] * st["r_swr"]) / st["k_s"]
    expected = steady_yaw_gain_per_sw(vx) / (1.0 + twist / (delta * st["i_sw"]))
    assert m["steady_yaw_rate_gain_1_per_s"] == pytest.approx(expected, rel=1e-3)
    # the response time of the linear bicycle driven by the recorded steering-wheel angle (the
    # robot's, smoothed by the driver's Butterworth): the same analysis on the model's yaw rate
    from scipy.signal import lsim
    from cosim.nms.feel.analyses import step_response
    from nms_models.vehicle import BicycleVehicle
    A, B, C, D = BicycleVehicle.from_parameters({}).lateral_state_space()
    # with the column's twist, quasi-static: delta = (sw - T / k_s) / i_sw, T = C_f alpha_f / (e r_swr),
    # alpha_f = delta - (vy + a r) / vx, so delta (1 + c) = sw / i_sw + c (vy + a r) / vx
    c = v["C_f"] / (st["e"] * st["r_swr"] * st["k_s"] * st["i_sw"])
    A_twist = A + np.outer(B[:, 0], [1 / vx, v["a"] / vx]) * c / (1 + c)
    t, sw = table["time"], table["steering.sw_angle"]
    r = lsim((A_twist, B[:, :1] / (1 + c), C[:1], D[:1, :1]), sw / st["i_sw"], t)[1]
    # within 3 ms: the two 1 ms coupling steps (robot -> steering -> vehicle) and the 2 ms output interval
    assert m["response_time_s"] == pytest.approx(step_response(t, sw, r)["response_time_s"], abs=3e-3)
    assert m["overshoot_pct"] >= 0.0


@pytest.mark.slow
def test_frequency_response_starts_at_the_steady_gain(run_scenario):
    s, _, _ = run_scenario("freq_response_80")
    assert s["status"] == "ok"
    m = s["metrics"]
    assert m["frequency_Hz"][0] <= 0.1 + 1e-9 and m["frequency_Hz"][-1] <= 3.0
    assert m["yaw_rate_gain_1_per_s"][0] == pytest.approx(steady_yaw_gain_per_sw(80 / 3.6), rel=0.03)
    assert min(m["yaw_rate_coherence"]) > 0.95           # a noiseless linear car: one input explains it all
    assert m["yaw_rate_phase_at_1Hz_deg"] < 0 and m["ay_phase_at_1Hz_deg"] < 0


@pytest.mark.slow
@pytest.mark.parametrize("sets", [(), (TYPICAL,)], ids=["table2", "typical_car"])
def test_steady_state_circle_understeer_gradient(sets, run_scenario):
    s, _, _ = run_scenario("steady_state_circle", sets=sets)
    assert s["status"] == "ok"
    plant = PARAMETER_SETS["typical_car"].values["vehicle"] if sets else {}
    _, _, K = bicycle(plant)
    K_deg_per_g = math.degrees(K) * G
    measured = s["metrics"]["understeer_gradient_deg_per_g"]
    # ISO 4138 measures the steering-wheel angle: the torsion bar's twist T / k_s adds compliance
    # understeer (dT/day) / (k_s i_sw) to the tyres' K (a steady turn: T = the column torque)
    steering = {k: p.value for k, p in STEERING.items()} | (PARAMETER_SETS["typical_car"].values["steering"] if sets else {})
    compliance = math.degrees(s["metrics"]["torque_gradient_Nm_per_g"] / (steering["k_s"] * steering["i_sw"]))
    assert measured == pytest.approx(K_deg_per_g + compliance, rel=2e-3)
    assert s["metrics"]["torque_gradient_Nm_per_g"] > 0


def test_parameter_sets_sit_under_the_files_values_and_the_sets():
    sc = scenario.read("weave_100")                   # sets vehicle.vx itself
    scenario.apply_overrides(sc, [TYPICAL, "steering.i_sw=18.0"])
    values = sc.parameters.values
    assert values["steering"]["e"] == 3.0 and values["steering"]["i_sw"] == 18.0
    assert values["vehicle"]["vx"] == pytest.approx(100 / 3.6)
    assert sc.parameters.origin[("steering", "e")] == "parameter set typical_car"
    scenario.apply_overrides(sc, ['scenario.parameter_set="table2"'])
    assert "e" not in values["steering"] and values["steering"]["i_sw"] == 18.0


@pytest.mark.parametrize("text, field", [
    ('analysis = "wave"', "scenario.analysis"),
    ('parameter_set = "typical"', "scenario.parameter_set"),
])
def test_unknown_choices_are_refused_with_a_suggestion(text, field, tmp_path):
    from cosim.master import UserError
    base = scenario.resolve("weave_100").read_text()
    path = tmp_path / "s.toml"
    path.write_text(base.replace('analysis = "weave"', text))
    with pytest.raises(UserError) as err:
        scenario.read(str(path))
    assert err.value.field == field and "did you mean" in err.value.fix


@pytest.mark.parametrize("old, new, field", [
    ('target_measure = "peak"\n', "", "input[0].target_measure"),
    ("target_ay = 1.96133", "target_ay = -1.0", "input[0].target_ay"),
    ('target_measure = "peak"', 'target_measure = "max"', "input[0].target_measure"),
])
def test_a_wrong_amplitude_target_is_refused(old, new, field, tmp_path):
    from cosim.master import UserError
    path = tmp_path / "s.toml"
    path.write_text(scenario.resolve("weave_100").read_text().replace(old, new))
    with pytest.raises(UserError) as err:
        scenario.read(str(path))
    assert err.value.field == field


def test_the_sweep_shape_is_a_smooth_logarithmic_sweep():
    from nms_models.signals import make_shape
    f = {"start": 2.0, "stop": 72.0, "f_start": 0.1, "f_stop": 3.0, "amplitude": 0.5}
    sweep = make_shape("sweep", f)
    t = np.arange(0.0, 74.0, 1e-3)
    x = np.array([sweep(ti) for ti in t])
    assert np.all(x[t <= 2.0] == 0.0) and np.all(x[t >= 72.0] == 0.0)
    assert np.max(np.abs(x)) == pytest.approx(0.5, rel=1e-3)
    # the instantaneous frequency (from the zero crossings) rises exponentially 0.1 -> 3 Hz
    zeros = t[1:][np.diff(np.signbit(x)) & (np.abs(x[1:]) < 0.1)]
    zeros = zeros[(zeros > 10) & (zeros < 64)]           # inside the fades
    f_measured = 1.0 / (2.0 * np.diff(zeros))             # half a period between crossings
    at = (zeros[1:] + zeros[:-1]) / 2
    expected = 0.1 * (3.0 / 0.1) ** ((at - 2.0) / 70.0)
    # crossings to 1 ms: at 3 Hz half a period is 167 ms, so the frequency is good to 1 %
    assert np.max(np.abs(f_measured / expected - 1)) < 0.01
    # C3 ends: the fade makes the first derivatives vanish at start and stop
    dx = np.diff(x) / 1e-3
    assert abs(dx[np.searchsorted(t, 2.0)]) < 1e-6 and abs(dx[np.searchsorted(t, 72.0) - 2]) < 1e-6
