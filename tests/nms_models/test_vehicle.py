"""Bicycle vehicle (eq. 1-14, interpretation D1) and tyres (eq. 21) against closed-form results."""
import math

import numpy as np
import pytest

from nms_models import parameters
from nms_models.tyres import pacejka_lateral_force
from nms_models.vehicle import BicycleVehicle, VehicleStepper

VEH = parameters.values(parameters.VEHICLE)


@pytest.mark.parametrize("C_r", [58000.0, 60000.0, 120000.0])   # oversteer, neutral, understeer
def test_steady_state_yaw_rate_gain_matches_closed_form(C_r):
    """r / delta = vx / (L + K vx^2), K = m (b C_r - a C_f) / (L C_f C_r), for any balance."""
    model = BicycleVehicle(**{**VEH, "C_r": C_r})
    stepper = VehicleStepper(model, 1e-3)
    delta = 0.01
    for _ in range(20000):
        stepper.step(delta, 0.0)
    L = VEH["a"] + VEH["b"]
    K = VEH["m"] * (VEH["b"] * C_r - VEH["a"] * VEH["C_f"]) / (L * VEH["C_f"] * C_r)
    expected = VEH["vx"] / (L + K * VEH["vx"] ** 2)
    assert stepper.x[1] / delta == pytest.approx(expected, rel=1e-6)
    assert model.steady_state_yaw_rate_gain() == pytest.approx(expected, rel=1e-12)


def test_lateral_matrices_are_eq12_with_the_1_over_I_of_spec_d1():
    model = BicycleVehicle(**VEH)
    A, B, _ = model.lateral_matrices()
    x = [0.3, 0.1, 0.0, 0.0, 0.0]
    delta = 0.02
    dvy, dr, *_ = model.derivatives(x, delta, 0.0)
    assert A @ x[:2] + B * delta == pytest.approx([dvy, dr], rel=1e-12)
    assert B[1] == pytest.approx(VEH["a"] * VEH["C_f"] / VEH["Iz"])


def test_body_disturbance_at_front_axle_gives_force_and_moment():
    model = BicycleVehicle(**VEH)
    dvy, dr, *_ = model.derivatives([0.0] * 5, 0.0, 5000.0)
    assert dvy == pytest.approx(5000.0 / VEH["m"])
    assert dr == pytest.approx(VEH["a"] * 5000.0 / VEH["Iz"])


def test_pacejka_curve_eq21_table3():
    B, C, D, E = 9.0, 2.4, 8500.0, 1.0
    assert pacejka_lateral_force(0.0, B, C, D, E) == 0.0
    eps = 1e-7
    slope = pacejka_lateral_force(eps, B, C, D, E) / eps
    assert slope == pytest.approx(B * C * D, rel=1e-6)         # cornering stiffness BCD
    alpha = np.linspace(0, 0.5, 5001)
    F = np.array([pacejka_lateral_force(a, B, C, D, E) for a in alpha])
    assert F.max() == pytest.approx(D, rel=1e-6)               # peak D
    # peak where C atan(...) = pi / 2: B a - E (B a - atan(B a)) = tan(pi / (2 C))
    a_peak = alpha[F.argmax()]
    Ba = B * a_peak
    assert Ba - E * (Ba - math.atan(Ba)) == pytest.approx(math.tan(math.pi / (2 * C)), abs=2e-3)
    assert pacejka_lateral_force(-0.1, B, C, D, E) == -pacejka_lateral_force(0.1, B, C, D, E)
    # thesis 6.3 / Fig. 24: stiffer than the linear tyre at small slip, the slope falling below
    # the linear 60 kN/rad after about 4 deg, the force itself below it at large slip
    assert pacejka_lateral_force(0.01, B, C, D, E) > 60000.0 * 0.01
    a4 = math.radians(4.0)
    assert (pacejka_lateral_force(a4 + eps, B, C, D, E) - pacejka_lateral_force(a4, B, C, D, E)) / eps < 60000.0
    assert pacejka_lateral_force(math.radians(10), B, C, D, E) < 60000.0 * math.radians(10)


def test_global_pose_of_straight_driving():
    stepper = VehicleStepper(BicycleVehicle(**VEH), 1e-3)
    for _ in range(1000):
        stepper.step(0.0, 0.0)
    vy, r, X, Y, psi = stepper.x
    assert X == pytest.approx(VEH["vx"], rel=1e-12) and Y == 0.0 and psi == 0.0


def test_heading_system_is_the_bicycle_of_derivatives_and_outputs():
    """The linear-tyre stepper's LinearSystem against the nonlinear model's own equations at
    random states (psi small: the lateral equations do not depend on it)."""
    model = BicycleVehicle(**VEH)
    S = model.heading_system()
    rng = np.random.default_rng(5)
    for _ in range(20):
        vy, r, psi, delta, F = rng.normal(scale=(0.5, 0.2, 0.3, 0.03, 800.0))
        dvy, dr, _, _, dpsi = model.derivatives([vy, r, 0.0, 0.0, psi], delta, F)
        assert S.A @ [vy, r, psi] + S.B @ [delta, F] == pytest.approx([dvy, dr, dpsi], rel=1e-12, abs=1e-12)
        assert S.C @ [vy, r, psi] + S.D @ [delta, F] == pytest.approx(model.outputs([vy, r], delta, F), rel=1e-12)


@pytest.mark.parametrize("h", [5e-4, 1e-3, 4e-3])
def test_exact_linear_step_agrees_with_fine_rk4_on_a_weave(h):
    """The exact step of [vy, r, psi] with Simpson's rule for X, Y against RK4 at 0.05 ms on the
    same inputs linear inside each macro step: both converge to the same solution (measured:
    3e-14 relative, the fine RK4's own error)."""
    model = BicycleVehicle(**VEH)
    stepper = VehicleStepper(model, h)
    x, prev = [0.0] * 5, None
    for k in range(int(4.0 / h)):
        t = k * h
        delta, F = 0.03 * math.sin(2.0 * t) + 0.01 * math.sin(9.0 * t), 500.0 * math.sin(3.0 * t)
        dd, dF = (0.0, 0.0) if prev is None else ((delta - prev[0]) / h, (F - prev[1]) / h)
        prev = (delta, F)
        x = model.step_rk4(x, delta, dd, F, dF, h, int(round(h / 5e-5)))
        y = stepper.step(delta, F)
    assert stepper.x == pytest.approx(x, rel=1e-12, abs=1e-12)
    assert y == pytest.approx(model.outputs(x, delta + dd * h, F + dF * h), rel=1e-12, abs=1e-12)
