"""Trivial pythonfmu FMUs for testing the generic master without any of our physics.

Ramp:        parameter slope; output y = slope * t (t at the end of the last step)
Integrator:  parameter x0, fail_at; input u; output x, explicit Euler x += h u over each step,
             and an error (fmi2Error with a message) in the step that starts at t >= fail_at
Typed:       parameters count (Integer, 1), flip (Boolean, true), mode (String, "plain" or
             "double"); inputs u and bias (start 0.75); output y = sign * count * k * (u + bias)
             with sign -1 if flip, k = 2 if mode is "double", from the inputs at the step's start
             (and at initialisation). Built only when asked for: build(out, ["Typed"])
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

SOURCES = {
    "Ramp": '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class Ramp(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.slope, self.y = 1.0, 0.0
        self.register_variable(Real("slope", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
        self.register_variable(Real("y", causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                                    initial=None))

    def do_step(self, t, h):
        self.y = self.slope * (t + h)
        return True
''',
    "Integrator": '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Status


class Integrator(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.x0, self.fail_at, self.u, self.x = 0.0, 1e9, 0.0, 0.0
        for name in ("x0", "fail_at"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
        self.register_variable(Real("u", causality=Fmi2Causality.input, variability=Fmi2Variability.continuous))
        self.register_variable(Real("x", causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                                    initial=None))

    def exit_initialization_mode(self):
        self.x = self.x0

    def do_step(self, t, h):
        if t >= self.fail_at - 1e-12:
            self.log("Integrator: told to fail", status=Fmi2Status.error)
            raise ValueError("told to fail")
        self.x += h * self.u
        return True
''',
}
EXTRA_SOURCES = {
    "Typed": '''
from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Status

FIXED = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)
INPUT = dict(causality=Fmi2Causality.input, variability=Fmi2Variability.continuous)


class Typed(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.count, self.flip, self.mode, self.u, self.bias, self.y = 1, True, "plain", 0.0, 0.75, 0.0
        self.register_variable(Integer("count", **FIXED))
        self.register_variable(Boolean("flip", **FIXED))
        self.register_variable(String("mode", **FIXED))
        self.register_variable(Real("u", **INPUT))
        self.register_variable(Real("bias", **INPUT))
        self.register_variable(Real("y", causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                                    initial=None))

    def _output(self):
        if self.mode not in ("plain", "double"):
            self.log(f"Typed: mode {self.mode!r} is neither plain nor double", status=Fmi2Status.error)
            raise ValueError(self.mode)
        sign = -1.0 if self.flip else 1.0
        return sign * self.count * (2.0 if self.mode == "double" else 1.0) * (self.u + self.bias)

    def exit_initialization_mode(self):
        self.y = self._output()

    def do_step(self, t, h):
        self.y = self._output()
        return True
''',
}


def build(out: Path, models=None) -> dict:
    """model -> path of the built FMU (default: those of SOURCES). Module names carry the
    process id: pythonfmu FMUs of one process share one interpreter."""
    from pythonfmu.builder import FmuBuilder
    saved = list(sys.path)
    paths = {}
    everything = {**SOURCES, **EXTRA_SOURCES}
    for model in models or SOURCES:
        source = everything[model]
        module = f"trivial_{model.lower()}_{os.getpid()}"
        script = out / f"{module}.py"
        script.write_text(source)
        try:
            paths[model] = Path(FmuBuilder.build_FMU(script, dest=out / f"{model}.fmu", needsExecutionTool="false",
                                                     canHandleVariableCommunicationStepSize="false"))
        finally:
            sys.modules.pop(module, None)
            sys.path[:] = saved
    return paths
