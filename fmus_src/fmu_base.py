"""Thin pythonfmu base shared by the three FMU wrappers (bundled into each FMU by build_fmus.py).

Declares parameters from a parameter table (name, start value, description; units are
added to the model description by the build step), inputs and outputs, and stores
their values as plain attributes, which is how pythonfmu reads and writes them.

Beyond pythonfmu's defaults (docs/importing.md):
- every String choice has an Enumeration twin ``<name>_enum`` for importers that cannot set
  Strings (declared Integer here; build_fmus.py turns it into an Enumeration with its items);
- the FMU state is complete: every attribute of the instance (steppers, delay lines, input
  histories, the current time), deep-copied on get and set, pickled for serialisation;
- ``check_parameters`` refuses, at fmi2ExitInitializationMode, a parameter outside the bounds of
  the parameter table (which build_fmus.py declares as min / max);
- ``stepper_for`` refuses a communication step that is not a positive finite number,
  ``step_in_substeps`` takes one above the models' limit as internal substeps, and
  ``check_outputs`` refuses an output that is not finite: each refusal a logged error, never OK.
"""
from __future__ import annotations

import copy
import math
import pickle

from pythonfmu import Boolean, DefaultExperiment, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Status

from nms_models.parameters import ENUM_SUFFIX, number_text
OUTPUT_BOUND = 1e9          # |output| beyond this is a diverged run, not a result
_NOT_STATE = frozenset({"vars", "log_queue", "_names_by_vr", "enumerations", "parameter_facts"})


class ThinSlave(Fmi2Slave):
    author = "nms-cosim"
    license = "MIT"
    # What importers run when the user gives no experiment. 1 s, because FMPy communicates at its
    # output interval and doubles that interval until at most 1000 points remain: with 1 s, 1 ms.
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.0, step_size=1e-3)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.enumerations = {}          # <name>_enum -> (name, String default, items)
        self.parameter_facts = {}       # Real parameter -> its entry of the parameter table (bounds)
        self.output_names = ()

    def add_parameters(self, table: dict):
        for name, par in table.items():
            setattr(self, name, float(par.value))
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed,
                                        description=f"{par.description} [{par.unit}] ({par.source})"))
            self.parameter_facts[name] = par

    def add_choice(self, name: str, start: str, description: str, items: tuple):
        """A String choice and its Enumeration twin <name>_enum: 0 leaves the choice to the
        String, i > 0 selects items[i - 1]."""
        setattr(self, name, start)
        self.register_variable(String(name, causality=Fmi2Causality.parameter,
                                      variability=Fmi2Variability.fixed, description=description))
        enum = name + ENUM_SUFFIX
        setattr(self, enum, 0)
        codes = ", ".join(f"{i} = {item}" for i, item in enumerate(items, 1))
        self.register_variable(Integer(enum, causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.fixed,
                                       description=f"{name} for importers without Strings: 0 = as {name} says, {codes}"))
        self.enumerations[enum] = (name, start, tuple(items))

    def choice(self, name: str) -> str:
        """The value of a choice: its Enumeration twin when set (non-zero), else the String."""
        enum = name + ENUM_SUFFIX
        _, start, items = self.enumerations[enum]
        code, text = getattr(self, enum), getattr(self, name)
        if code == 0:
            return text
        if not 1 <= code <= len(items):
            self.fail(f"{self.modelName}: {enum} = {code} is not one of 0..{len(items)}")
        value = items[code - 1]
        if text not in (start, value):
            self.fail(f"{self.modelName}: {name} = {text!r} and {enum} = {code} ({value!r}) disagree; set only one")
        return value

    def add_switch(self, name: str, start: bool, description: str):
        setattr(self, name, start)
        self.register_variable(Boolean(name, causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.fixed, description=description))

    def add_inputs(self, ports: dict):
        for name, description in ports.items():
            setattr(self, name, 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.input,
                                        variability=Fmi2Variability.continuous,
                                        description=description))

    def add_outputs(self, ports: dict):
        self.output_names += tuple(ports)
        for name, description in ports.items():
            setattr(self, name, 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.output,
                                        variability=Fmi2Variability.continuous,
                                        initial=None, description=description))

    # pythonfmu calls these for every fmi2GetReal / fmi2SetReal: plain attribute access by
    # value reference instead of the per-variable getter and setter closures. A value reference
    # that is not a Real variable's is refused, as pythonfmu's own accessors refuse it.
    def get_real(self, vrs):
        try:
            names = self._names_by_vr
        except AttributeError:
            names = self._real_names()
        d = self.__dict__
        try:
            return [d[names[vr]] for vr in vrs]
        except KeyError:
            raise TypeError(self._not_real(vrs)) from None

    def set_real(self, vrs, values):
        try:
            names = self._names_by_vr
        except AttributeError:
            names = self._real_names()
        d = self.__dict__
        try:
            for vr, value in zip(vrs, values):
                d[names[vr]] = value
        except KeyError:
            raise TypeError(self._not_real(vrs)) from None

    def _real_names(self):
        """value reference -> attribute name of every Real variable, made at the first access."""
        names = self._names_by_vr = {vr: v.local_name for vr, v in self.vars.items() if isinstance(v, Real)}
        return names

    def _not_real(self, vrs) -> str:
        bad = next(vr for vr in vrs if vr not in self._names_by_vr)
        return f"{self.modelName}: valueReference {bad} is not a Real variable of this FMU"

    # FMU state: the whole instance, so that a restored or deserialised FMU continues exactly
    def _get_fmu_state(self):
        attrs = {k: v for k, v in self.__dict__.items() if k not in _NOT_STATE}
        return {"model": _model_key(self), "attrs": copy.deepcopy(attrs)}

    def _set_fmu_state(self, state):
        if not isinstance(state, dict) or state.get("model") != _model_key(self):
            got = state.get("model") if isinstance(state, dict) else type(state).__name__
            self.fail(f"{self.modelName}: the FMU state comes from {got}, not from this FMU ({_model_key(self)})")
        self.__dict__.update(copy.deepcopy(state["attrs"]))

    @staticmethod
    def _fmu_state_to_bytes(state) -> bytes:
        return pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL)

    @staticmethod
    def _fmu_state_from_bytes(data: bytes):
        return pickle.loads(data)

    def stepper_for(self, step_size: float, limit: float, stepper_class, model):
        """The stepper for this step, or None (a logged error) for a communication step outside
        (0, limit], the range the models are validated for.

        Made at the first step, re-discretised when the host changes the step. A difference
        below 1e-9 of the step is the host's time arithmetic (a step computed as t_k+1 - t_k from
        nanoseconds, as libcosim does), not a change: the step stays as it is, or every step
        would be discretised anew. The wrappers call this only when step_size differs from the
        stepper's h: the steady path of do_step costs one comparison. A longer finite step
        reaches it from step_in_substeps as its substep."""
        if not 0.0 < step_size <= limit:
            why = "is not a positive finite number" if not 0.0 < step_size < math.inf else \
                f"is outside (0, {limit}] s, the range this FMU's stepper is validated for"
            self.log(f"{self.modelName}: communication step {step_size!r} s {why}; give a finite step > 0 s "
                     f"(steps above {limit} s are taken in internal substeps of at most {limit} s)",
                     status=Fmi2Status.error)
            return None
        if self.stepper is None:
            self.stepper = stepper_class(model, step_size)
        elif abs(step_size - self.stepper.h) > 1e-9 * self.stepper.h:
            self.stepper.retime(step_size)
        return self.stepper

    def step_in_substeps(self, current_time: float, step_size: float, limit: float, stepper_class, model,
                         inputs) -> bool:
        """A communication step above limit as n = ceil(step_size / limit) internal substeps of
        step_size / n, each the FMU's own do_step with its stepper discretised at step_size / n.
        False (a logged error) for a step that is not finite or an output that is not.

        Inputs are known at the communication points only, and inside a step the FMU extrapolates
        them linearly from their last two samples: substep j gets each input (names in ``inputs``)
        on that line, u_k + (u_k - u_k-1) / h_k-1 * j step_size / n, with slope 0 when the
        previous communication point is not known here (the first step, or one after a step at
        or below the limit). The stepper's own extrapolation stays on the line: in substep 0 it
        extrapolates from its samples at t_k-1 and t_k, in substep j >= 1 from those of the
        substeps before, on the line; after the last substep its samples (``SAMPLES``) are set
        back to the communication point's (t_k, spacing step_size), so the next step, long or
        not, extrapolates from communication points as every step does. The host's input values
        are restored; the outputs at t_k + step_size are the last substep's."""
        if not math.isfinite(step_size):
            return self.stepper_for(step_size, limit, stepper_class, model) is not None   # refused, logged
        fresh = self.stepper is None
        n = max(1, math.ceil(step_size / limit - 1e-9))       # a step computed from times may jitter
        stepper = self.stepper_for(min(step_size / n, limit), limit, stepper_class, model)
        h = stepper.h
        d = self.__dict__
        u = [d[name] for name in inputs]
        last = d.get("_last_communication")                 # (t_k as it ended, its inputs, its step)
        if not fresh and last is not None and abs(current_time - last[0]) <= 1e-6 * step_size:
            slopes = [(a - b) / last[2] for a, b in zip(u, last[1])]
        else:                                              # no earlier sample known to the substeps
            slopes = [0.0] * len(u)
            for name in stepper.SAMPLES:
                if name in stepper.__dict__:
                    setattr(stepper, name, None)
        ok = self.do_step(current_time, h)
        samples = {name: value for name, value in stepper.__dict__.items() if name in stepper.SAMPLES}
        for j in range(1, n):
            if not ok:
                break
            s = j * h
            d.update((name, a + b * s) for name, a, b in zip(inputs, u, slopes))
            ok = self.do_step(current_time + s, h)
        d.update(zip(inputs, u))
        stepper.__dict__.update(samples)
        stepper.h_last = step_size
        self._last_communication = (current_time + step_size, u, step_size)
        return ok

    def check_outputs(self, time: float, values) -> bool:
        """False (a logged error) when one of the outputs just set (their values given) is not
        finite or beyond OUTPUT_BOUND."""
        if sum(map(abs, values)) <= OUTPUT_BOUND:
            return True                  # every output finite and in range (NaN compares False)
        d = self.__dict__
        for name in self.output_names:
            value = d[name]
            if not (math.isfinite(value) and abs(value) <= OUTPUT_BOUND):
                self.log(f"{self.modelName}: output {name} = {value!r} at t = {time!r} s: the run has diverged "
                         f"(check the parameters and the communication step)", status=Fmi2Status.error)
                return False
        return True

    def values_of(self, table: dict) -> dict:
        return {name: getattr(self, name) for name in table}

    def check_parameters(self):
        """Refuse (fmi2Error) a Real parameter outside its bounds in the parameter table, naming
        it, its value and the allowed range. Every parameter is fixed: the wrappers call this
        first in exit_initialization_mode, once, and nothing is checked per step."""
        d = self.__dict__
        for name, par in self.parameter_facts.items():
            value = d[name]
            if not par.admits(value):
                self.fail(f"{self.modelName}: {name} = {number_text(value)} is outside {par.range_text()}")

    def fail(self, message: str):
        """Report a configuration error to the importer's logger, then raise (fmi2Error)."""
        self.log(message, status=Fmi2Status.error)
        raise ValueError(message)


def _model_key(slave) -> str:
    """The FMU's class with its build-hashed module name: states do not cross builds."""
    cls = type(slave)
    return f"{cls.__module__}.{cls.__qualname__}"
