"""DriverNMS FMU: the new NMS driver model (thesis chapters 3-5) around nms_models.driver."""
from fmu_base import ThinSlave

from nms_models import parameters as P
from nms_models.driver import DESIRED_SOURCES, VARIANTS, VISUAL_DELAYS, DriverStepper, NMSDriver, make_road
from nms_models.internal_model import INTERNAL_MODELS

INPUTS = {
    "sw_angle": "steering-wheel angle [rad]",
    "sw_rate": "steering-wheel rate [rad/s]",
    "veh_X": "vehicle CG global X [m]",
    "veh_Y": "vehicle CG global Y [m]",
    "veh_psi": "vehicle yaw angle [rad]",
    "veh_vy": "vehicle lateral velocity (body frame) [m/s]",
    "veh_yaw_rate": "vehicle yaw rate [rad/s]",
    "sw_angle_command": "imposed desired steering-wheel angle when desired_source = 'input' [rad]",
}
OUTPUTS = {
    "T_hand": "hand torque on the steering wheel [N.m]",
    "sw_angle_desired": "desired steering-wheel angle after the visual lag [rad]",
    "T_brain": "brain command after the torque limiter [N.m]",
    "T_muscle": "muscle torque out of the activation dynamics [N.m]",
    "T_intrinsic": "intrinsic visco-elastic torque about the moving reference [N.m]",
    "T_reflex": "delayed spindle + GTO reflex torque [N.m]",
    "T_correction": "correction torque (PID behind tau_corr) [N.m]",
    "T_cocontraction": "co-contraction torque K_int / 1.8, eq. (25) with e = 1 [N.m]",
    "arm_angle": "arm (hand) angle [rad]",
    "preview_angle": "preview controller output before the visual lag [rad]",
    "T_feedforward": "inverse internal model output [N.m]",
    "limiter_clip_count": "macro steps in which the torque limiter clipped [1]",
}
PORT_UNITS = {"sw_angle": "rad", "sw_rate": "rad/s", "veh_X": "m", "veh_Y": "m", "veh_psi": "rad",
              "veh_vy": "m/s", "veh_yaw_rate": "rad/s", "sw_angle_command": "rad",
              "sw_angle_desired": "rad", "arm_angle": "rad", "preview_angle": "rad",
              **{k: "N.m" for k in OUTPUTS if k.startswith("T_")}}
INTERNAL = {f"im_{k}": v for k, v in {**P.VEHICLE, **P.STEERING}.items() if k in P.INTERNAL_MODEL_COPY}


class DriverNMS(ThinSlave):
    description = "Neuromuscular driver model with moving reference and inverse internal model"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.add_parameters(P.DRIVER)
        self.add_parameters(P.PREVIEW)
        self.add_parameters(INTERNAL)
        self.add_choice("variant", "nms", "driver variant: " + " | ".join(VARIANTS))
        self.add_choice("visual_delay", "erlang", "visual delay model: " + " | ".join(VISUAL_DELAYS))
        self.add_choice("desired_source", "preview", "desired angle from: " + " | ".join(DESIRED_SOURCES))
        self.add_choice("road", "iso3888_1", "road: iso3888_1 | straight | path of an x,y CSV")
        self.add_choice("internal_model", "full", "inverse internal model (SPEC D8): " + " | ".join(INTERNAL_MODELS))
        self.add_switch("enable_intrinsic", True, "intrinsic stiffness and damping active (5.2.3)")
        self.add_switch("enable_reflexes", True, "spindle and GTO reflexes active (5.2.3)")
        self.add_switch("enable_correction", True, "correction torque PID active (5.1.2)")
        self.add_inputs(INPUTS)
        self.add_outputs(OUTPUTS)
        self.stepper = None

    def exit_initialization_mode(self):
        params = {**self.values_of(P.DRIVER), **self.values_of(P.PREVIEW)}
        internal = {k[3:]: getattr(self, k) for k in INTERNAL}
        try:
            road = make_road(self.road, params) if self.desired_source == "preview" else None
            self.driver = NMSDriver(params, internal, self.variant, self.visual_delay,
                                    self.desired_source, road, self.enable_intrinsic,
                                    self.enable_reflexes, self.enable_correction, self.internal_model)
        except (ValueError, OSError) as err:
            self.fail(f"DriverNMS: {err}")
        self.stepper = None

    def do_step(self, current_time, step_size):
        if self.stepper is None or abs(self.stepper.h - step_size) > 1e-12:
            if self.stepper is not None:
                self.fail("DriverNMS: the macro step must stay fixed")
            self.stepper = DriverStepper(self.driver, step_size)
        out = self.stepper.step(current_time, self.sw_angle, self.sw_rate, self.veh_X, self.veh_Y,
                                self.veh_psi, self.veh_vy, self.veh_yaw_rate, self.sw_angle_command)
        self.__dict__.update(out)
        return True
