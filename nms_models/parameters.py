"""Default parameter sets: thesis Tables 1-3 with the corrections of docs/interpretations.md, as data.

Each entry: name -> Parameter(value, unit, description, source). Names are the
thesis symbols (docs/interpretations.md, FMU ports). All values in SI units (interpretation D3).
"""
from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Parameter:
    value: float
    unit: str
    description: str
    source: str
    # The bounds (interpretation C9): a scenario and --set are checked against them
    # (cosim/nms/scenarios/values.py), the FMUs declare them (build_fmus.py) and refuse a value
    # outside them at fmi2ExitInitializationMode (fmus_src/fmu_base.py). None: unbounded.
    min: float | None = None
    max: float | None = None
    min_exclusive: bool = False     # True: value > min, else value >= min

    @property
    def nominal(self) -> float:
        """A typical magnitude (the FMI nominal): |default|, or 1 for a default of 0."""
        return abs(self.value) or 1.0

    def admits(self, value: float) -> bool:
        """value is finite and within the bounds (an unbounded side is open: inf is refused)."""
        return math.isfinite(value) \
            and (self.min is None or (value > self.min if self.min_exclusive else value >= self.min)) \
            and (self.max is None or value <= self.max)

    def range_text(self) -> str:
        """The allowed range as an interval: [0, 1], (0, inf), (-inf, 1]."""
        low = "(-inf" if self.min is None else ("(" if self.min_exclusive else "[") + number_text(self.min)
        return f"{low}, " + ("inf)" if self.max is None else number_text(self.max) + "]")


def number_text(value: float) -> str:
    """A number in a message: the shortest text that reads back the same, 5 rather than 5.0."""
    text = repr(float(value))
    return text[:-2] if text.endswith(".0") else text


# The bounds of the tables below (interpretations C9 and C10): physics first (a quantity that
# must be positive, such as a mass, an inertia, a speed, a ratio or a lag's time constant; one
# that may be zero, such as a stiffness, a damping, a delay or a feedback gain whose sign the
# model fixes; a level from 0 to 1; Pacejka's E <= 1; at least one lag stage), and within it the
# plausible range: values no car, steering system or driver has are refused before a run,
# however well they would compute (a vehicle of 1e-300 kg, a preview gain of 1e300). The ranges
# are generous, decades around every value of the thesis, the shipped scenarios, sweeps and
# optimisations: speeds to 100 m/s, masses from 1 kg (a model car) to 1e5 kg (a heavy truck),
# stiffnesses and gains to 1e6, delays and time constants to 5 s. A positive quantity's lower
# bound is then a small positive value instead of an open 0; a count of lag stages is at most
# 50, which also bounds the size of the driver's matrices.
LEVEL = {"min": 0.0, "max": 1.0}


def between(low: float, high: float) -> dict:
    """The plausible range [low, high] as a parameter's bounds (both included)."""
    return {"min": float(low), "max": float(high)}


# A String choice's Enumeration twin, for importers that cannot set Strings, is the Integer
# parameter <choice>ENUM_SUFFIX (fmus_src/fmu_base.py declares it, build_fmus.py types it).
ENUM_SUFFIX = "_enum"

VEHICLE = {
    "vx": Parameter(80 / 3.6, "m/s", "forward speed (constant)", "Table 2", **between(0.1, 100)),
    "m": Parameter(1700.0, "kg", "vehicle mass", "Table 2", **between(1, 1e5)),
    "Iz": Parameter(2500.0, "kg.m2", "yaw inertia J_z", "Table 2", **between(0.01, 1e7)),
    "a": Parameter(1.44, "m", "CG to front axle", "Table 2", **between(0.01, 20)),
    "b": Parameter(1.448, "m", "CG to rear axle", "interpretation D1 (wheelbase 2.888 m)", **between(0.01, 20)),
    "C_f": Parameter(60000.0, "N/rad", "front axle cornering stiffness (linear tyres)", "Table 2", **between(0, 1e7)),
    "C_r": Parameter(60000.0, "N/rad", "rear axle cornering stiffness (linear tyres)", "Table 2", **between(0, 1e7)),
    "pac_B": Parameter(9.0, "1", "Pacejka stiffness factor B", "Table 3", **between(0, 100)),
    "pac_C": Parameter(2.4, "1", "Pacejka shape factor C", "Table 3", **between(0, 10)),
    "pac_D": Parameter(8500.0, "N", "Pacejka peak factor D = F_z per axle", "Table 3", **between(0, 1e7)),
    "pac_E": Parameter(1.0, "1", "Pacejka curvature factor E", "Table 3", **between(-100, 1)),
}

STEERING = {
    "J_s": Parameter(0.16, "kg.m2", "steering wheel inertia", "Table 2", **between(1e-4, 10)),
    "b_sw": Parameter(0.07, "N.m.s/rad", "steering wheel damping", "Table 2", **between(0, 1000)),
    "k_s": Parameter(170.0, "N.m/rad", "steering column (rod) stiffness", "Table 2", **between(0, 1e6)),
    "b_s": Parameter(0.2, "N.m.s/rad", "steering column (rod) damping", "Table 2", **between(0, 1e4)),
    "m_r": Parameter(50.0, "kg", "rack mass", "Table 2", **between(0.1, 1e4)),
    "b_r": Parameter(0.0, "N.s/m", "rack damping", "Table 2", **between(0, 1e6)),
    "r_swr": Parameter(6000.0 * math.pi / 180.0, "rad/m", "pinion ratio, 6000 deg/m", "Table 2, interpretation D2", **between(1, 1e4)),
    "i_sw": Parameter(14.7, "1", "overall steering ratio (wheel angle / road-wheel angle)", "Table 2", **between(0.1, 100)),
    "e": Parameter(100.0, "1", "tyre force to rack force ratio, F_r = F_y,front / e (lumped kinematics)",
                   "Table 2", **between(0.1, 1e4)),
    "K_assist": Parameter(0.0, "1", "power assist gain, T_assist = K_assist T_s (0..10 Nm/Nm); with the EPS the "
                          "parametric boost curve's on-centre gain", "interpretation D2", **between(0, 100)),
    # The EPS (steering_model = "eps", nms_models/steering.py); the linear steering system ignores them.
    "J_motor": Parameter(0.0, "kg.m2", "EPS: assist motor and gear inertia referred to the pinion", "EPS, our model",
                         **between(0, 10)),
    "tau_assist": Parameter(0.001, "s", "EPS: time constant of the assist motor's torque (current loop and "
                            "torque-sensor filter)", "EPS, our model", **between(1e-4, 1)),
    "K_boost_high": Parameter(0.0, "1", "EPS: parametric boost curve's gain beyond the knee [Nm/Nm]",
                              "EPS, our model", **between(0, 100)),
    "T_boost_knee": Parameter(0.0, "N.m", "EPS: parametric boost curve's knee (torsion-bar torque where the gain "
                              "changes from K_assist to K_boost_high)", "EPS, our model", **between(0, 100)),
    "v_boost": Parameter(80 / 3.6, "m/s", "EPS: vehicle speed the boost curve is read at (the run copies the "
                         "vehicle's vx)", "EPS, our model", **between(0, 120)),
    "T_fric_column": Parameter(0.0, "N.m", "EPS: Coulomb (breakaway) friction torque of the upper column",
                               "EPS, our model", **between(0, 100)),
    "a_presl_column": Parameter(0.005, "rad", "EPS: presliding angle of the column friction (Dahl: stiffness "
                                "T_fric_column / a_presl_column)", "EPS, our model", **between(1e-6, 1)),
    "F_fric_rack": Parameter(0.0, "N", "EPS: Coulomb (breakaway) friction force of rack, pinion and motor gear",
                             "EPS, our model", **between(0, 1e5)),
    "x_presl_rack": Parameter(1e-4, "m", "EPS: presliding travel of the rack friction (Dahl: stiffness "
                              "F_fric_rack / x_presl_rack)", "EPS, our model", **between(1e-7, 0.01)),
}
# The steering system's String parameters: the model, and the boost curve's CSV (steering.py).
STEERING_CHOICES = {
    "steering_model": ("linear", "steering system: linear (the thesis' eq. 16-20) | eps (torsion bar, boost "
                                 "curve, motor, friction)"),
}
STEERING_TEXTS = {
    "boost_curve": ("", "EPS: boost-curve CSV (header torsion_bar_torque_Nm then speeds in km/h, cells the assist "
                        "at the pinion in Nm); empty: the parametric curve K_assist / T_boost_knee / K_boost_high"),
}

DRIVER = {
    "T_limit": Parameter(50.0, "N.m", "torque limiter on the brain command", "Table 1, interpretation D11", **between(1e-3, 1e4)),
    "f_act": Parameter(2.17, "Hz", "activation dynamics eigenfrequency", "Table 1, eq. 15", **between(0.01, 100)),
    "beta_act": Parameter(0.74, "1", "activation dynamics relative damping", "Table 1, eq. 15", **between(1e-3, 100)),
    "K_gto": Parameter(0.0, "1", "Golgi tendon organ gain (muscle force feedback)", "Table 1", **between(0, 1000)),
    "tau_gto": Parameter(0.0284, "s", "GTO neural delay", "Table 1", **between(0, 5)),
    "J_arm": Parameter(0.16, "kg.m2", "arm inertia (both arms, about the wheel axis)", "Table 1", **between(1e-4, 10)),
    "K_int_relax": Parameter(4.9056, "N.m/rad", "intrinsic stiffness at u_cc = 0", "Table 1", **between(0, 1e6)),
    "B_int_relax": Parameter(0.6671, "N.m.s/rad", "intrinsic damping at u_cc = 0", "Table 1", **between(0, 1e6)),
    "K_int_tensed": Parameter(100.0, "N.m/rad", "intrinsic stiffness at u_cc = 1", "Table 1", **between(0, 1e6)),
    "B_int_tensed": Parameter(1.0, "N.m.s/rad", "intrinsic damping at u_cc = 1", "Table 1", **between(0, 1e6)),
    "K_p_relax": Parameter(0.0, "N.m/rad", "spindle position gain at u_spin = 0", "Table 1", **between(0, 1e6)),
    "K_v_relax": Parameter(0.27, "N.m.s/rad", "spindle velocity gain at u_spin = 0", "Table 1", **between(0, 1e6)),
    "K_p_tensed": Parameter(8.20, "N.m/rad", "spindle position gain at u_spin = 1", "Table 1", **between(0, 1e6)),
    "K_v_tensed": Parameter(3.37, "N.m.s/rad", "spindle velocity gain at u_spin = 1", "Table 1", **between(0, 1e6)),
    "tau_spin": Parameter(0.0284, "s", "spinal (spindle reflex) delay", "Table 1", **between(0, 5)),
    "K_cont": Parameter(636.86, "N.m/rad", "hand-wheel contact stiffness", "Table 1", **between(0.01, 1e6)),
    "B_cont": Parameter(13.27, "N.m.s/rad", "hand-wheel contact damping", "Table 1", **between(0, 1e6)),
    "P_corr": Parameter(0.6, "N.m/rad", "correction torque PID: proportional gain", "Table 1", **between(0, 1e6)),
    "I_corr": Parameter(4.0, "N.m/(rad.s)", "correction torque PID: integral gain", "Table 1", **between(0, 1e6)),
    "D_corr": Parameter(0.0, "N.m.s/rad", "correction torque PID: derivative gain", "Table 1", **between(0, 1e6)),
    "tau_corr": Parameter(0.5, "s", "correction torque brain processing delay", "section 5.1.2", **between(0, 5)),
    "u_cc": Parameter(0.0, "1", "co-contraction level (0 relaxed .. 1 full)", "section 4.1.1", **LEVEL),
    "u_spin": Parameter(0.0, "1", "spindle gain scaling (0 relaxed .. 1 tensed)", "section 4.1.1", **LEVEL),
    "f_butterworth": Parameter(100.0, "Hz", "cutoff of the 5th-order Butterworth in the inverse model",
                               "section 5.1.2", **between(1, 1e4)),
    "K_brain_original": Parameter(1.0, "N.m/rad", "original model: desired angle to brain command",
                                  "interpretation D6", **between(0, 1e6)),
    "K_servo": Parameter(400.0, "N.m/rad", "angle-servo baseline: position gain", "interpretation D7", **between(0, 1e6)),
    "B_servo": Parameter(8.0, "N.m.s/rad", "angle-servo baseline: rate gain", "interpretation D7", **between(0, 1e6)),
}

PREVIEW = {
    "T_prev": Parameter(0.2, "s", "preview (look-ahead) time", "section 6.1", **between(0, 10)),
    "P_y": Parameter(1.6, "rad/m", "gain on the previewed lateral error", "section 6.1", **between(0, 1000)),
    "P_psi": Parameter(13.0, "rad/rad", "gain on the previewed yaw angle error", "section 6.1", **between(0, 1000)),
    "tau_visual": Parameter(0.16, "s", "visual (brain) processing delay, mean", "section 3, interpretation D5", **between(1e-3, 5)),
    "n_visual_stages": Parameter(6.0, "1", "first-order stages of the Erlang visual lag", "interpretation D5", **between(1, 50)),
    "tau_proprio": Parameter(0.0284, "s", "Smith predictor: proprioceptive lag of the steering angle driving the "
                             "internal vehicle model, and the smoothing lag of the command", "interpretation D5", **between(1e-4, 5)),
    "vehicle_width": Parameter(1.85, "m", "vehicle width w for the ISO 3888-1 lanes", "interpretation D10", **between(0, 10)),
    "vehicle_length": Parameter(4.7, "m", "vehicle body length for the ISO 3888-1 cone strikes: a typical length for "
                                "the Table 2 car's 2.888 m wheelbase (the thesis gives none); the body is a rectangle "
                                "vehicle_length x vehicle_width centred at the CG", "interpretation D10", **between(0.1, 50)),
    "road_x_start": Parameter(20.0, "m", "X at which the lane-change course begins", "our choice", **between(-1e6, 1e6)),
}


# Every parameter of the tables by name (no name is in two tables).
BY_NAME = {name: p for table in (VEHICLE, STEERING, DRIVER, PREVIEW) for name, p in table.items()}


def values(table: dict) -> dict:
    return {k: p.value for k, p in table.items()}


# Plant parameters the driver's internal model keeps its own copy of (interpretation D8).
INTERNAL_MODEL_COPY = ("vx", "m", "Iz", "a", "b", "C_f", "C_r",
                       "J_s", "b_sw", "k_s", "b_s", "m_r", "b_r", "r_swr", "i_sw", "e", "K_assist")
