"""Steering system (eq. 16-20 as interpretation D2) and the free steering + vehicle system (interpretation H2)."""
import numpy as np
import pytest

from nms_models import parameters
from nms_models.internal_model import arm_steering_vehicle, steering_vehicle
from nms_models.steering import SteeringStepper, steering_system

STEER = parameters.values(parameters.STEERING)
VEH = parameters.values(parameters.VEHICLE)
ARM = {k: parameters.DRIVER[k].value for k in ("J_arm", "K_cont", "B_cont", "f_act", "beta_act")}


def steering_with_vehicle(K_assist=0.0):
    """Linear steering + bicycle: input T_hand, states [th, w, x, v, vy, r]."""
    sv = steering_vehicle(**{**STEER, **VEH, "K_assist": K_assist})
    return sv.A, sv.B[:, 0]


def test_static_steering_stiffness_at_80_kmh_is_about_093_Nm_per_rad():
    """interpretation D2: about 0.93 Nm/rad at the wheel with Table 2 values."""
    A, B = steering_with_vehicle()
    x_ss = np.linalg.solve(A, -B * 1.0)          # 1 Nm held on the wheel
    stiffness = 1.0 / x_ss[0]
    assert stiffness == pytest.approx(0.93, abs=0.02)
    # closed form: column in series with the tyre-to-wheel stiffness
    L = VEH["a"] + VEH["b"]
    vx, m = VEH["vx"], VEH["m"]
    K_us = m * (VEH["b"] * VEH["C_r"] - VEH["a"] * VEH["C_f"]) / (L * VEH["C_f"] * VEH["C_r"])
    r_over_delta = vx / (L + K_us * vx ** 2)
    Fyf_over_delta = m * vx * r_over_delta * VEH["b"] / L
    k_tyre = Fyf_over_delta / STEER["e"] / STEER["r_swr"] / STEER["i_sw"]   # Nm/rad at the wheel
    assert stiffness == pytest.approx(1.0 / (1.0 / k_tyre + 1.0 / STEER["k_s"]), rel=1e-9)


def test_assist_gain_divides_the_static_torque():
    A0, B0 = steering_with_vehicle(0.0)
    A1, B1 = steering_with_vehicle(4.0)
    k0 = 1.0 / np.linalg.solve(A0, -B0)[0]
    k1 = 1.0 / np.linalg.solve(A1, -B1)[0]
    assert k1 < k0 / 3.0


def test_rack_mode_is_about_31_Hz():
    """interpretation H3: the rack mode sets the stiff coupling."""
    A, _ = steering_with_vehicle()
    f = np.abs(np.linalg.eigvals(A).imag).max() / (2 * np.pi)
    assert 28.0 < f < 34.0


def test_arm_inertia_alone_makes_the_free_system_unstable():
    """interpretation H2: arm inertia + contact + steering + vehicle (no intrinsic, no reflexes) grows."""
    G = arm_steering_vehicle(**ARM, **STEER, **VEH)
    assert np.linalg.eigvals(G.A).real.max() > 0.1


def test_exact_step_spins_up_the_free_wheel_and_rack_on_b_sw():
    """No tyre force, b_r = 0: 1 Nm spins wheel and rack up with time constant J_tot / b_sw,
    J_tot = J_s + m_r / r_swr^2 (the column mode has long died out)."""
    s = steering_system(**STEER)
    stepper = SteeringStepper(s, 1e-3)
    t = 20.0
    for _ in range(int(t / 1e-3)):
        stepper.step(1.0, 0.0, 0.0)
    J_tot = STEER["J_s"] + STEER["m_r"] / STEER["r_swr"] ** 2
    expected = (1.0 / STEER["b_sw"]) * (1.0 - np.exp(-t * STEER["b_sw"] / J_tot))
    assert stepper.y[1] == pytest.approx(expected, rel=1e-6)


def test_rack_force_on_the_rack_path_is_Fy_over_e():
    s = steering_system(**STEER)
    y = s.C @ np.zeros(4) + s.D @ np.array([0.0, 5000.0, 0.0])
    assert y[6] == pytest.approx(50.0)
