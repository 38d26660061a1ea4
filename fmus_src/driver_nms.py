"""DriverNMS FMU: the new NMS driver model (thesis chapters 3-5) around nms_models.driver."""
from fmu_base import ThinSlave

from nms_models import parameters
from nms_models.driver import CHOICES, INTERNAL_COPY, OUTPUTS, SWITCHES, DriverStepper, driver_from_parameters
from nms_models.lti import MAX_STEP
from nms_models.road import NAMED_ROADS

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
PORT_UNITS = {"sw_angle": "rad", "sw_rate": "rad/s", "veh_X": "m", "veh_Y": "m", "veh_psi": "rad",
              "veh_vy": "m/s", "veh_yaw_rate": "rad/s", "sw_angle_command": "rad",
              "sw_angle_desired": "rad", "arm_angle": "rad", "preview_angle": "rad",
              **{k: "N.m" for k in OUTPUTS if k.startswith("T_")}}


class DriverNMS(ThinSlave):
    description = "Neuromuscular driver model with moving reference and inverse internal model"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.add_parameters(parameters.DRIVER)
        self.add_parameters(parameters.PREVIEW)
        self.add_parameters(INTERNAL_COPY)
        for name, (start, allowed, description) in CHOICES.items():
            self.add_choice(name, start, description, allowed or NAMED_ROADS)
        for name, (start, description) in SWITCHES.items():
            self.add_switch(name, start, description)
        self.add_inputs(INPUTS)
        self.add_outputs(OUTPUTS)
        self.stepper = None

    def exit_initialization_mode(self):
        self.check_parameters()
        values = {name: getattr(self, name) for name in (*parameters.DRIVER, *parameters.PREVIEW, *INTERNAL_COPY, *SWITCHES)}
        values.update({name: self.choice(name) for name in CHOICES})
        try:
            self.driver = driver_from_parameters(values)
        except (ValueError, OSError) as err:
            self.fail(f"DriverNMS: {err}")
        self.stepper = None

    def do_step(self, current_time, step_size):
        stepper = self.stepper
        if stepper is None or step_size != stepper.h:        # the first step, a changed step, or substeps
            if step_size > MAX_STEP:
                return self.step_in_substeps(current_time, step_size, MAX_STEP, DriverStepper, self.driver, INPUTS)
            stepper = self.stepper_for(step_size, MAX_STEP, DriverStepper, self.driver)
            if stepper is None:
                return False
        out = stepper.step(current_time, self.sw_angle, self.sw_rate, self.veh_X, self.veh_Y,
                           self.veh_psi, self.veh_vy, self.veh_yaw_rate, self.sw_angle_command)
        self.__dict__.update(out)
        return self.check_outputs(current_time + step_size, out.values())
