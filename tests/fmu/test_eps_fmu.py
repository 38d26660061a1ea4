"""The SteeringSystem FMU with steering_model = "eps": the same steps as nms_models.steering, stable at
the 1 ms macro step and at long communication steps, bad boost curves refused; the linear
default steps exactly as SteeringStepper."""
import math

import fmpy
import numpy as np
import pytest

from cosim.resources import SCENARIOS
from nms_models.steering import EpsSteering, EpsStepper
from nms_models.parameter_sets import PARAMETER_SETS
from nms_models.steering import SteeringStepper, steering_from_parameters

EPS = {k: v for k, v in PARAMETER_SETS["eps_car"].values["steering"].items()}
EPS.update(boost_curve=str(SCENARIOS / "eps_car_boost.csv"), v_boost=100 / 3.6)


def hand_torque():
    """A 3 Nm, 0.5 Hz hand torque as fmpy input (linear between the samples)."""
    t = np.arange(0.0, 2.001, 1e-3)
    signal = np.zeros(len(t), dtype=[("time", float), ("T_hand", float)])
    signal["time"], signal["T_hand"] = t, 3.0 * np.sin(2 * math.pi * 0.5 * t)     # the others stay 0
    return signal


def simulate(fmu_dir, start_values, step):
    return fmpy.simulate_fmu(str(fmu_dir / "SteeringSystem.fmu"), stop_time=2.0, step_size=step,
                             output_interval=step, start_values=start_values, input=hand_torque(),
                             output=["sw_angle", "x_rack", "T_assist"])


def stepper_outputs(stepper, n, h):
    """The stepper driven as the FMU is: the input sampled at each communication point (fmpy
    interpolates its input table at its own time arithmetic: equal to a few ulp, so the
    comparisons below allow 1e-12 of the signal)."""
    return np.array([stepper.step(3.0 * math.sin(2 * math.pi * 0.5 * k * h), 0.0, 0.0) for k in range(n)])


def same(a, b) -> bool:
    return np.max(np.abs(a - b)) <= 1e-12 * np.max(np.abs(b))


def test_eps_fmu_steps_as_the_model_code_at_1_ms(fmu_dir):
    result = simulate(fmu_dir, EPS, 1e-3)
    y = stepper_outputs(EpsStepper(EpsSteering(EPS), 1e-3), 2000, 1e-3)
    assert same(result["sw_angle"][1:], y[:, 0]) and same(result["T_assist"][1:], y[:, 5])
    assert np.max(np.abs(result["T_assist"])) > 1.0          # the boost curve acted


def test_eps_fmu_is_stable_at_long_communication_steps(fmu_dir):
    """20 ms steps (internal substeps) follow the 1 ms run to the extrapolation's error."""
    fine, coarse = simulate(fmu_dir, EPS, 1e-3), simulate(fmu_dir, EPS, 2e-2)
    at = np.interp(coarse["time"], fine["time"], fine["sw_angle"])
    assert np.max(np.abs(coarse["sw_angle"] - at)) < 0.05 * np.max(np.abs(fine["sw_angle"]))


def test_linear_default_steps_exactly_as_the_steering_stepper(fmu_dir):
    result = simulate(fmu_dir, {}, 1e-3)
    y = stepper_outputs(SteeringStepper(steering_from_parameters({}), 1e-3), 2000, 1e-3)
    assert same(result["sw_angle"][1:], y[:, 0]) and same(result["x_rack"][1:], y[:, 3])


def test_a_bad_boost_curve_is_refused_at_initialisation(fmu_dir, tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("torsion_bar_torque_Nm,100\n0,0\n1,-1\n")
    with pytest.raises(Exception, match="fmi2ExitInitializationMode|failed"):
        simulate(fmu_dir, {**EPS, "boost_curve": str(bad)}, 1e-3)
