"""The ISO steering-feel analysis of a run whose scenario names one ([scenario] analysis): the
recorded columns and the parameter values in, the metrics of feel.py out (summary.json).

    weave                ISO 13674-1   torque / ay, angle / ay and torque / angle loops
    step_steer           ISO 7401      yaw-rate gain, response and peak response times, overshoot
    frequency_response   ISO 7401      gain and phase of yaw rate and ay over the angle, bandwidth
    steady_state_circle  ISO 4138      understeer and steering-torque gradients

The steering-wheel angle is the steering system's (steering.sw_angle), the torque the one
between hands and wheel (driver.T_hand): with the steering robot the robot's, with the NMS
driver the driver's.
"""
from __future__ import annotations

import numpy as np

from . import analyses as feel


def sine_frequency(sc) -> float:
    """The frequency of the scenario's sinusoidal steering input (the weave's)."""
    for spec in sc.experiment.inputs:
        if spec["shape"] == "sine":
            return spec["fields"]["frequency"]
    raise ValueError(f"{sc.name}: a weave needs a sine input")


def metrics(sc, data: dict, parameters: dict) -> dict:
    """The analysis the scenario names, on a completed run."""
    t, sw, T = data["time"], data["steering.sw_angle"], data["driver.T_hand"]
    r, ay = data["vehicle.yaw_rate"], data["vehicle.ay"]
    analysis = sc.experiment.analysis
    if analysis == "weave":
        window = sc.experiment.amplitude_window
        cycles = int(round(window * sine_frequency(sc))) if window else 3
        return feel.weave(t, sw, T, ay, sine_frequency(sc), cycles=cycles)
    if analysis == "step_steer":
        return feel.step_response(t, sw, r, ay)
    if analysis == "frequency_response":
        return feel.frequency_response_metrics(t, sw, r, ay)
    if analysis == "steady_state_circle":
        # the forward speed vx of delta = (L / vx^2 + K) ay: the velocity along the heading (the
        # path speed also holds the side slip's vy), whatever the vehicle FMU
        psi = data["vehicle.psi"]
        speed = float(np.mean(np.gradient(data["vehicle.X"], t) * np.cos(psi) + np.gradient(data["vehicle.Y"], t) * np.sin(psi)))
        axles = parameters["vehicle"] if "a" in parameters["vehicle"] else \
            {k: parameters["driver"][f"im_{k}"] for k in "ab"}     # a swapped vehicle: as identified
        wheelbase = axles["a"] + axles["b"]
        return feel.steady_state_circle(sw, ay, T, speed, wheelbase, parameters["steering"]["i_sw"])
    raise ValueError(f"unknown analysis {analysis!r}")
