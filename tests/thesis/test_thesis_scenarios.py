"""The thesis' experiments of chapters 5 and 6 through the co-simulation (floors of issue 2).

Each test states the thesis' value beside ours; the numbers are in docs/results.md.
"""
import numpy as np
import pytest

from nms_models import parameters
from nms_models.internal_model import steering_vehicle

pytestmark = pytest.mark.slow


def at(data, column, t):
    return float(np.interp(t, data["time"], data[column]))


def test_new_model_follows_one_radian_step(run_scenario):
    summary, data, _ = run_scenario("ff_step")
    assert summary["status"] == "ok"
    assert abs(summary["metrics"]["final_sw_angle_rad"] - 1.0) < 0.01       # thesis: follows closely
    assert summary["metrics"]["limiter_clipped_samples"] == 0


def test_original_model_falls_short_of_one_radian(run_scenario):
    summary, _, _ = run_scenario("ff_step_original")
    assert 0.12 < summary["metrics"]["final_sw_angle_rad"] < 0.20             # thesis: 0.15 rad


def test_arm_inertia_alone_is_unstable_under_rack_force(run_scenario):
    summary, data, _ = run_scenario("rack_force_inertia_only")
    assert summary["status"] == "uncontrollable"                              # thesis Fig. 18 red
    assert "two turns" in summary["message"]
    sw = np.abs(data["steering.sw_angle"])
    t = data["time"]
    # the unstable mode 0.26 +- 1.43j rad/s (test_steering) grows 3.1x per 4.4 s period
    assert sw[t > t[-1] - 1].max() > 2 * sw[(t > 4) & (t < 5)].max()


def test_correction_torque_compensates_the_rack_force_within_4_s(run_scenario):
    summary, data, _ = run_scenario("rack_force")
    late = data["time"] >= 2.0 + 4.0                                          # step midpoint + 4 s
    assert np.max(np.abs(data["steering.sw_angle"][late])) < 0.02             # thesis: fully, in 4 s


def steering_with_vehicle():
    """Linear steering + bicycle (Table 2): input T_hand, states [th, w, x, v, vy, r]."""
    sv = steering_vehicle(**{**parameters.values(parameters.STEERING), **parameters.values(parameters.VEHICLE)})
    return sv.A, sv.B[:, 0]


@pytest.mark.parametrize("name", ["rack_force_intrinsic", "rack_force_reflexes"])
def test_intrinsic_stiffness_holds_the_static_deflection(run_scenario, name):
    """Without correction the wheel settles where the arm spring (K_int in series with the
    contact, about the fixed reference 0) balances 200 N on the rack against the steering
    + vehicle: the static solution of the linear system."""
    summary, data, _ = run_scenario(name)
    drv = parameters.values(parameters.DRIVER)
    K_arm = 1.0 / (1.0 / drv["K_int_relax"] + 1.0 / drv["K_cont"])
    A, B_T = steering_with_vehicle()
    A = A.copy()
    A[:, 0] -= B_T * K_arm                      # T_hand = -K_arm th_sw
    B_F = np.zeros(6)
    B_F[3] = -1.0 / parameters.STEERING["m_r"].value     # rack force input row
    x_ss = np.linalg.solve(A, -B_F * 200.0)
    assert summary["metrics"]["final_sw_angle_rad"] == pytest.approx(x_ss[0], rel=0.01)


def test_lissajous_torque_amplitude_at_150_deg(run_scenario):
    summary, _, _ = run_scenario("lissajous_80")
    m = summary["metrics"]
    assert 2.0 <= m["T_hand_amplitude_Nm"] <= 4.0                             # thesis Fig. 16: ~3 Nm
    # the imposed 150 deg pass the Erlang visual lag: |1 / (1 + j w tau / 6)^6| at 0.5 Hz
    lag = abs(1.0 / (1.0 + 1j * np.pi * 0.16 / 6) ** 6)
    assert m["sw_angle_amplitude_rad"] == pytest.approx(np.radians(150) * lag, rel=0.01)
    # closed form: the dynamic stiffness of steering + vehicle at 0.5 Hz, T / th = 1 / G(j w)
    A, B = steering_with_vehicle()
    Z = 1.0 / np.linalg.solve(1j * np.pi * np.eye(6) - A, B)[0]
    assert m["T_hand_amplitude_Nm"] == pytest.approx(abs(Z) * m["sw_angle_amplitude_rad"], rel=0.01)
    assert Z.real < 0       # inertia-dominated at 0.5 Hz: J_s w^2 = 1.58 > 0.93 Nm/rad (docs/results.md)


def test_double_lane_change_at_80_kmh_stays_realistic(run_scenario):
    summary, _, _ = run_scenario("dlc_80")
    m = summary["metrics"]
    assert summary["status"] == "ok"
    assert m["max_abs_ay_g"] < 1.2                                            # thesis: about 1 g
    assert m["limiter_clipped_samples"] == 0                                  # interpretation H1
    # the fraction of samples in which |T_hand| increases: measured 0.537 (thesis Table 5: 0.396)
    assert m["cocontraction_time_factor_e"] == pytest.approx(0.537, abs=0.01)


def test_double_lane_change_at_20_kmh(run_scenario):
    summary, _, _ = run_scenario("dlc_20")
    assert summary["status"] == "ok"
    assert summary["metrics"]["limiter_clipped_samples"] == 0
    assert summary["metrics"]["max_abs_lateral_error_m"] < 0.5


def test_high_preview_gains_lose_the_car_with_the_visual_lag_on_the_output(run_scenario):
    """Thesis Fig. 20 red: P_y = P_psi = 20 tracks best at 2.5 g. With the 0.16 s lag on the
    preview output (interpretation D5) the loop has no phase margin left and the driver loses the car:
    an expected disagreement, explained in docs/results.md."""
    summary, _, _ = run_scenario("dlc_80_high_gain")
    assert summary["status"] == "uncontrollable"


def test_lane_keeping_drift_ordered_preview_relaxed_cocontracted(run_scenario):
    drift = {name: run_scenario(f"lane_keeping_{name}")[0]["metrics"]["max_abs_lateral_error_m"]
             for name in ("preview_only", "relaxed", "cocontracted")}
    assert drift["preview_only"] > drift["relaxed"] > drift["cocontracted"]   # thesis 38 / 8 / ~0 cm
    assert 0.05 <= drift["relaxed"] <= 0.12
    assert drift["cocontracted"] < 0.02


def test_8_Hz_disturbance_is_absorbed(run_scenario):
    summary, _, _ = run_scenario("hf_8Hz")
    assert summary["status"] == "ok"
    assert summary["metrics"]["max_abs_lateral_error_m"] < 0.05


SMITH = ('driver.visual_delay="smith"',)


def test_smith_predictor_lane_change_is_unclipped_and_tracks_as_well(run_scenario):
    """interpretation D5's perception-delay variant: the pose is perceived 0.16 s late and the driver's
    vehicle model fills in the gap; the command itself passes only the 28 ms felt lag."""
    summary, _, _ = run_scenario("dlc_80", sets=SMITH)
    m = summary["metrics"]
    assert summary["status"] == "ok" and m["limiter_clipped_samples"] == 0
    assert m["max_abs_lateral_error_m"] < run_scenario("dlc_80")[0]["metrics"]["max_abs_lateral_error_m"]


def test_high_preview_gains_track_best_when_the_delay_is_compensated(run_scenario):
    """Thesis Fig. 20: P_y = P_psi = 20 follows the road more closely than 1.6 / 13."""
    high = run_scenario("dlc_80_high_gain", sets=SMITH)[0]
    base = run_scenario("dlc_80", sets=SMITH)[0]
    assert high["status"] == "ok" and high["metrics"]["limiter_clipped_samples"] == 0
    assert high["metrics"]["J_P"] < 0.5 * base["metrics"]["J_P"]
    assert high["metrics"]["max_abs_ay_g"] > base["metrics"]["max_abs_ay_g"]
