"""SignalSource FMU: one [[input]] of a scenario (shape, fields, gain) as its output y, so that an
SSP carries the scenario's inputs (cosim export). The time function is nms_models.signals'
make_shape, the one `cosim run` adds to the input: y(t_k) is the manipulator's value at t_k."""
import math

from fmu_base import ThinSlave
from pythonfmu import Fmi2Causality, Fmi2Variability, Integer
from pythonfmu.enums import Fmi2Status

from nms_models.signals import SHAPES, SOURCE, TABLE_POINTS, communication_time, make_shape, source_fields

OUTPUTS = {"y": "gain times the time function of the shape at the communication point"}
PORT_UNITS = {name: p.unit for name, p in SOURCE.items()}


class SignalSource(ThinSlave):
    description = "one scenario input: smooth step, pulse, sine, sweep, table or constant, times a gain"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.add_parameters(SOURCE)
        self.add_choice("shape", "constant", "shape of the time function: " + " | ".join(SHAPES), SHAPES)
        self.points = 0
        self.register_variable(Integer("points", causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.fixed,
                                       description=f"points of a table (time_i, value_i), at most {TABLE_POINTS}"))
        self.add_outputs(OUTPUTS)
        self.signal = None
        self.grid = None          # the first communication step: the grid of the host's points

    def exit_initialization_mode(self):
        self.check_parameters()
        shape = self.choice("shape")
        if shape == "table" and not 2 <= self.points <= TABLE_POINTS:
            self.fail(f"SignalSource: points = {self.points} is outside [2, {TABLE_POINTS}] for a table")
        try:
            self.signal = make_shape(shape, source_fields(shape, self.__dict__))
            self.y = self.gain * self.signal(0.0)
        except (ArithmeticError, ValueError) as err:      # e.g. a sweep with f_stop = f_start
            self.fail(f"SignalSource: the {shape} of these parameters has no value: {err}")

    def do_step(self, current_time, step_size):
        if not 0.0 < step_size < math.inf:
            self.log(f"SignalSource: communication step {step_size!r} s is not a positive finite number; "
                     "give a finite step > 0 s", status=Fmi2Status.error)
            return False
        if self.grid is None:
            self.grid = step_size
        self.y = y = self.gain * self.signal(communication_time(current_time, step_size, self.grid))
        return self.check_outputs(current_time + step_size, (y,))

    # the time function is a closure: rebuilt from the parameters, not pickled into a state
    def _get_fmu_state(self):
        state = super()._get_fmu_state()
        state["attrs"].pop("signal", None)
        return state

    def _set_fmu_state(self, state):
        super()._set_fmu_state(state)
        shape = self.choice("shape")
        self.signal = make_shape(shape, source_fields(shape, self.__dict__))
