"""VehicleBicycle FMU: 2-DOF bicycle with linear or Pacejka tyres around nms_models.vehicle."""
from fmu_base import ThinSlave

from nms_models import parameters
from nms_models.lti import MAX_STEP
from nms_models.vehicle import TYRE_MODELS, BicycleVehicle, VehicleStepper

INPUTS = {
    "delta_front": "front road-wheel angle [rad]",
    "F_dist_front": "lateral disturbance force on the body at the front axle [N]",
}
OUTPUTS = {
    "Fy_front": "front axle lateral tyre force [N]",
    "alpha_front": "front axle slip angle [rad]",
    "X": "CG global X [m]",
    "Y": "CG global Y [m]",
    "psi": "yaw angle [rad]",
    "yaw_rate": "yaw rate [rad/s]",
    "vy": "lateral velocity, body frame [m/s]",
    "ay": "lateral acceleration [m/s2]",
}
PORT_UNITS = {"delta_front": "rad", "F_dist_front": "N", "Fy_front": "N", "alpha_front": "rad",
              "X": "m", "Y": "m", "psi": "rad", "yaw_rate": "rad/s", "vy": "m/s", "ay": "m/s2"}


class VehicleBicycle(ThinSlave):
    description = "2-DOF bicycle vehicle (E60 530i data), linear or Pacejka tyres, global pose"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.add_parameters(parameters.VEHICLE)
        self.add_choice("tyre_model", "linear", "tyre model: " + " | ".join(TYRE_MODELS), TYRE_MODELS)
        self.add_inputs(INPUTS)
        self.add_outputs(OUTPUTS)
        self.stepper = None

    def exit_initialization_mode(self):
        self.check_parameters()
        params = self.values_of(parameters.VEHICLE)
        try:
            self.model = BicycleVehicle.from_parameters({**params, "tyre_model": self.choice("tyre_model")})
        except ValueError as err:
            self.fail(f"VehicleBicycle: {err}")
        self.stepper = None

    def do_step(self, current_time, step_size):
        st = self.stepper
        if st is None or step_size != st.h:                  # the first step, a changed step, or substeps
            if step_size > MAX_STEP:
                return self.step_in_substeps(current_time, step_size, MAX_STEP, VehicleStepper, self.model, INPUTS)
            st = self.stepper_for(step_size, MAX_STEP, VehicleStepper, self.model)
            if st is None:
                return False
        y = self.Fy_front, self.alpha_front, self.ay = st.step(self.delta_front, self.F_dist_front)
        x = self.vy, self.yaw_rate, self.X, self.Y, self.psi = st.x
        return self.check_outputs(current_time + step_size, (*y, *x))
