"""SteeringSystem FMU: wheel, column, rack, assist and ratio (interpretation D2) around nms_models.steering,
or with steering_model = "eps" the EPS beside it there (same ports)."""
from fmu_base import ThinSlave
from pythonfmu import Fmi2Causality, Fmi2Variability, String

from nms_models import parameters
from nms_models.lti import MAX_STEP
from nms_models.steering import STEERING_MODELS, EpsSteering, EpsStepper, SteeringStepper, steering_from_parameters

INPUTS = {
    "T_hand": "hand torque on the steering wheel [N.m]",
    "Fy_front": "front axle lateral tyre force [N]",
    "F_rack_dist": "force applied directly to the rack (positive pushes x negative) [N]",
}
OUTPUTS = {
    "sw_angle": "steering-wheel angle [rad]",
    "sw_rate": "steering-wheel rate [rad/s]",
    "delta_front": "front road-wheel angle [rad]",
    "x_rack": "rack displacement [m]",
    "T_column": "torque in the steering column T_s [N.m]",
    "T_assist": "power assist torque [N.m]",
    "F_rack": "force on the rack from tyres and disturbance [N]",
}
PORT_UNITS = {"T_hand": "N.m", "Fy_front": "N", "F_rack_dist": "N", "sw_angle": "rad",
              "sw_rate": "rad/s", "delta_front": "rad", "x_rack": "m", "T_column": "N.m",
              "T_assist": "N.m", "F_rack": "N"}


class SteeringSystem(ThinSlave):
    description = "Steering system: wheel inertia, column, rack, power assist, ratio"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.add_parameters(parameters.STEERING)
        for name, (start, description) in parameters.STEERING_CHOICES.items():
            self.add_choice(name, start, description, STEERING_MODELS)
        for name, (start, description) in parameters.STEERING_TEXTS.items():
            setattr(self, name, start)
            self.register_variable(String(name, causality=Fmi2Causality.parameter,
                                          variability=Fmi2Variability.fixed, description=description))
        self.add_inputs(INPUTS)
        self.add_outputs(OUTPUTS)
        self.stepper = None

    def exit_initialization_mode(self):
        self.check_parameters()
        params = self.values_of(parameters.STEERING)
        model = self.choice("steering_model")
        if model not in STEERING_MODELS:
            self.fail(f"SteeringSystem: steering_model = {model!r} is not one of {', '.join(STEERING_MODELS)}")
        if model == "eps":
            try:
                self.system = EpsSteering({**params, "boost_curve": self.boost_curve})
            except (ValueError, OSError) as err:
                self.fail(f"SteeringSystem: boost_curve {self.boost_curve}: {err}")
            self.stepper_class = EpsStepper
        else:
            self.system = steering_from_parameters(params)
            self.stepper_class = SteeringStepper
        self.stepper = None

    def do_step(self, current_time, step_size):
        stepper = self.stepper
        if stepper is None or step_size != stepper.h:        # the first step, a changed step, or substeps
            if step_size > MAX_STEP:
                return self.step_in_substeps(current_time, step_size, MAX_STEP, self.stepper_class, self.system, INPUTS)
            stepper = self.stepper_for(step_size, MAX_STEP, self.stepper_class, self.system)
            if stepper is None:
                return False
        y = stepper.step(self.T_hand, self.Fy_front, self.F_rack_dist)
        self.sw_angle, self.sw_rate, self.delta_front, self.x_rack, self.T_column, self.T_assist, self.F_rack = y
        return self.check_outputs(current_time + step_size, y)
