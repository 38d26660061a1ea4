"""NMS arm blocks (chapter 4, Table 1) against closed-form results."""
import math

import numpy as np
import pytest

from nms_models import parameters
from nms_models.nms import arm_system, scaled, torque_limiter

DRV = parameters.values(parameters.DRIVER)
ARM = {k: DRV[k] for k in ("J_arm", "K_cont", "B_cont", "f_act", "beta_act")}


def test_activation_dynamics_eigenfrequency_and_damping():
    """Eq. (15): 2nd-order low pass, f = 2.17 Hz, beta = 0.74."""
    A = arm_system(**ARM).A[:2, :2]
    lam = np.linalg.eigvals(A)
    w0 = abs(lam[0])
    assert w0 / (2 * math.pi) == pytest.approx(2.17, rel=1e-12)
    assert -lam[0].real / w0 == pytest.approx(0.74, rel=1e-12)
    # unit DC gain from brain command to muscle torque
    sys = arm_system(**ARM)
    x_ss = np.linalg.solve(sys.A[:2, :2], -sys.B[:2, 0])
    assert x_ss[0] == pytest.approx(1.0)


@pytest.mark.parametrize("u_cc", [0.0, 0.5, 1.0])
def test_static_arm_stiffness_is_intrinsic_in_series_with_contact(u_cc):
    """Clamped wheel, arm pushed by 1 Nm of muscle torque: the intrinsic spring (to the fixed
    reference) and the contact spring (to the wheel) act in parallel on the arm."""
    K_int = scaled(DRV["K_int_relax"], DRV["K_int_tensed"], u_cc)
    sys = arm_system(**ARM, K_int=K_int, B_int=1.0)
    u = np.array([1.0, 0.0, 0.0, 0.0, 0.0])        # u_act = 1 Nm, wheel held at 0
    x = np.linalg.solve(sys.A, -sys.B @ u)
    y = sys.C @ x + sys.D @ u
    assert x[2] == pytest.approx(1.0 / (K_int + DRV["K_cont"]), rel=1e-12)
    assert y[0] - y[1] == pytest.approx(1.0, rel=1e-12)   # muscle = hand torque - T_int


def test_cocontraction_scaling_table_1():
    assert scaled(DRV["K_int_relax"], DRV["K_int_tensed"], 0.0) == DRV["K_int_relax"]
    assert scaled(DRV["K_int_relax"], DRV["K_int_tensed"], 1.0) == 100.0
    assert scaled(DRV["K_v_relax"], DRV["K_v_tensed"], 1.0) == 3.37


def test_torque_limiter_clips_at_50_Nm():
    assert torque_limiter(80.0, 50.0) == 50.0
    assert torque_limiter(-80.0, 50.0) == -50.0
    assert torque_limiter(12.0, 50.0) == 12.0
