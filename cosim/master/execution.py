"""The execution of a system: instances, an algorithm, manipulators and observers over time.

    ex = Execution(system, FixedStepAlgorithm(1e-3), output_interval=0.01,
                   manipulators=[...], observers=[CsvRecorder("results.csv")])
    result = ex.run(until=7.0)            # initialize, simulate_until, terminate on every path

or step by step: ex.initialize(); ex.step(); ex.simulate_until(2.0); ...; ex.terminate().
A whole execution can be saved and restored (save_state / restore_state), also into a fresh
execution of the same system: every FMU's serialised state and the step count.
Errors become a RunResult: an observer's StopRun keeps its status, an FMU that refuses a call
gives "failed" with that FMU's own first error message, an output that is NaN or infinite
gives "failed" naming the instance, the port and the time (it is never observed). Bad input
raises UserError before any FMU is instantiated.

Stopping is the caller's policy, as in FMPy's simulate_fmu: step_finished(t) is asked before
every macro step from t; False ends the run as "stopped", a StopRun it raises ends it with that
status and message. fmu_calls() is a context manager entered around every stretch of FMU code
(the tool defers signals there: cosim/runner/stopping.py).
"""
from __future__ import annotations

import math
import time as wallclock
from contextlib import nullcontext
from dataclasses import dataclass

from .algorithm import AdaptiveStepAlgorithm, FixedStepAlgorithm, non_finite, raw
from .errors import FmuCallFailed, StopRun, UserError
from .slave import Slave
from .system import SystemStructure


FMI_STATUS = ("fmi2OK", "fmi2Warning", "fmi2Discard", "fmi2Error", "fmi2Fatal", "fmi2Pending")


@dataclass
class RunResult:
    status: str            # ok | failed | stopped | the status of a StopRun (an observer's, step_finished's)
    message: str
    t_end: float
    wall_seconds: float
    steps: int


@dataclass(frozen=True)
class ExecutionState:
    """A saved execution: the step count and, per instance, its FMU's GUID and serialised state."""
    k: int
    time: float
    fmus: dict              # instance -> (guid, bytes)


class Execution:
    def __init__(self, system: SystemStructure, algorithm: FixedStepAlgorithm,
                 output_interval: float | None = None, manipulators=(), observers=(),
                 step_finished=None, fmu_calls=nullcontext):
        self.system, self.algorithm = system, algorithm
        self.step_finished, self.fmu_calls = step_finished, fmu_calls
        h = algorithm.h
        self.every = max(1, int(round((output_interval or h) / h)))
        self.manipulators, self.observers = list(manipulators), list(observers)
        self.slaves = {name: Slave(name, inst.fmu, inst.where) for name, inst in system.instances.items()}
        for c in system.connections:
            self.resolve(*c.source, ("output",))
            self.resolve(*c.target, ("input",))
        for m in self.manipulators:
            self.resolve(m.instance, m.port, ("input",))
        for name, inst in system.instances.items():
            self.slaves[name].model.check_start_values(inst.start_values, inst.where, name)
        self.k, self.result = 0, None
        self.k_end = 0                     # the tick simulate_until steps to (an adaptive step ends there at the latest)
        self._wall0 = None
        if isinstance(algorithm, AdaptiveStepAlgorithm):   # k counts its ticks; one step() is one accepted macro step
            self.step = lambda: algorithm.advance(self)

    # -- set-up queries ----------------------------------------------------------------
    def resolve(self, instance: str, port: str, causality: tuple[str, ...]):
        """The FMU variable behind a port; UserError if it does not exist with that causality."""
        inst = self.system.instances[instance]
        p = inst.port(port)
        field = f"{instance}.ports.{port}" if inst.ports else f"{instance}.{port}"
        self.slaves[instance].model.variable(p.variable, causality, inst.where, field)
        return p

    def recorded_columns(self):
        """(column names instance.port, per slave: fmu output names, factors, offsets)."""
        columns, plan = [], {}
        for name, inst in self.system.instances.items():
            port_of = {p.variable: (port, p) for port, p in inst.ports.items()}
            outs = self.slaves[name].model.outputs()
            factors, offsets = [], []
            for var in outs:
                port, p = port_of.get(var, (var, None))
                columns.append(f"{name}.{port}")
                factors.append(p.factor if p else 1.0)
                offsets.append(p.offset if p else 0.0)
            plan[name] = (outs, factors, offsets)
        return columns, plan

    def parameter_values(self) -> dict:
        """instance -> every FMU parameter with the value this execution uses."""
        return {name: self.slaves[name].model.parameter_values(inst.start_values)
                for name, inst in self.system.instances.items()}

    @property
    def time(self) -> float:
        return self.k * self.algorithm.h

    # -- lifecycle ----------------------------------------------------------------------
    def initialize(self):
        """Instantiate, set start values, leave initialisation mode, observe t = 0."""
        self._wall0 = wallclock.perf_counter()
        for slave in self.slaves.values():
            slave.instantiate()
        for name, slave in self.slaves.items():
            inst = self.system.instances[name]
            slave.initialize(inst.start_values, inst.where)
        self.algorithm.setup(self.system, self.slaves, self.manipulators)
        columns, self._sample = self.recorded_columns()[0], self._sampler()
        for obs in self.observers:
            obs.start(columns)
        self._exchange_and_observe()

    def step(self):
        """One macro step from t_k to t_k+1, then the exchange (and observation) at t_k+1."""
        self.algorithm.do_step(self.time)
        self.k += 1
        self._exchange_and_observe()

    def after_step(self):
        """The exchange (and observation) at the time a step of the algorithm's own ended."""
        self._exchange_and_observe()

    def _exchange_and_observe(self):
        t = self.time
        self.algorithm.exchange(t)
        if self.k % self.every == 0:
            values = self._sample()
            for obs in self.observers:
                obs.observe(t, values)

    def simulate_until(self, t_end: float) -> RunResult:
        """Step until t_end (rounded to a whole number of steps). Returns the result so far;
        after a stop or a failure the execution is over."""
        if self._wall0 is None:
            raise RuntimeError("initialize() the execution first")
        if self.result is not None and self.result.status != "ok":
            raise RuntimeError(f"the execution has ended ({self.result.status})")
        n = self.k_end = int(round(t_end / self.algorithm.h))
        step, finished = self.step, self.step_finished
        try:
            with self.fmu_calls():
                while self.k < n:
                    if finished is not None and finished(self.time) is False:
                        raise StopRun("stopped", f"step_finished ended the run at t = {self.time:.4f} s")
                    step()
            self.result = self._result("ok", "")
        except StopRun as err:
            self.result = self._result(err.status, err.message)
        except UserError:
            raise
        except Exception as err:
            self.result = self._failed(err)
        return self.result

    def save_state(self) -> ExecutionState:
        """The state of every FMU (serialised, so it outlives the instances) at the current time.
        Observers are not part of it: what they recorded stays recorded."""
        self._require_state_support()
        fmus = {}
        for name, slave in self.slaves.items():
            state = slave.fmu.getFMUstate()
            try:
                fmus[name] = (slave.md.guid, bytes(slave.fmu.serializeFMUstate(state)))
            finally:
                slave.fmu.freeFMUstate(state)
        return ExecutionState(self.k, self.time, fmus)

    def restore_state(self, state: ExecutionState):
        """Continue from a saved state (of this or another initialised execution of the same FMUs)."""
        self._require_state_support()
        if set(state.fmus) != set(self.slaves):
            raise UserError("restore_state", "instances", f"the state holds {sorted(state.fmus)}, "
                            f"this execution {sorted(self.slaves)}", "restore into the system it was saved from")
        for name, (guid, data) in state.fmus.items():
            slave = self.slaves[name]
            if guid != slave.md.guid:
                raise UserError("restore_state", name, f"the state was saved from another build of "
                                f"{slave.path.name} (GUID {guid}, this one {slave.md.guid})",
                                "restore into the same FMU files")
            fmu_state = slave.fmu.deSerializeFMUstate(data)
            try:
                slave.fmu.setFMUstate(fmu_state)
            finally:
                slave.fmu.freeFMUstate(fmu_state)
        self.k, self.result = state.k, None

    def _require_state_support(self):
        if self._wall0 is None:
            raise RuntimeError("initialize() the execution first")
        for name, slave in self.slaves.items():
            cs = slave.md.coSimulation
            if not (cs.canGetAndSetFMUstate and cs.canSerializeFMUstate):
                raise UserError(str(slave.path), name, "the FMU does not declare canGetAndSetFMUstate "
                                "and canSerializeFMUstate", "save and restore only executions of FMUs that can")

    def terminate(self):
        """Terminate and free every instance (on every path), then stop the observers."""
        for slave in self.slaves.values():
            slave.close()
        result = self.result or self._result("failed", "not run")
        for obs in self.observers:
            obs.stop(result)

    def run(self, until: float) -> RunResult:
        try:
            try:
                with self.fmu_calls():         # instantiation runs FMU code too
                    self.initialize()
            except UserError:
                raise
            except StopRun as err:
                self.result = self._result(err.status, err.message)
                return self.result
            except Exception as err:
                self.result = self._failed(err)
                return self.result
            return self.simulate_until(until)
        finally:
            self.terminate()

    # -- internals ----------------------------------------------------------------------
    def _result(self, status, message) -> RunResult:
        wall = wallclock.perf_counter() - self._wall0 if self._wall0 is not None else 0.0
        return RunResult(status, message, self.time, wall, self.algorithm.macro_steps(self.k))

    def _failed(self, err) -> RunResult:
        """An FMU refused a call: the root cause is the FMU's own first error message (the
        refusing FMU's, else the first FMU that logged an error), else the call and its status."""
        slaves = list(self.slaves.values())
        if isinstance(err, FmuCallFailed):
            name, call, status = err.args
            refusing = self.slaves[name]
            refusing.healthy = False
            slaves = [refusing] + [s for s in slaves if s is not refusing]
            fallback = f"{name}: {call} returned {FMI_STATUS[status] if 0 <= status < 6 else status} " \
                       "and logged no message"
        else:
            fallback = f"{type(err).__name__}: {err}"
        culprit = next((s for s in slaves if any(st >= 3 for st, _ in s.messages)), None) or \
            next((s for s in slaves if s.messages), None)
        detail = f"{culprit.name}: {culprit.first_error()}" if culprit else fallback
        return self._result("failed", f"t = {self.time:.4f} s: {detail}")

    def _sampler(self):
        """sample(): every Real output of every instance, port transformations applied; a value
        that is not finite stops the run before anyone observes it."""
        columns, plan = self.recorded_columns()
        ports = [tuple(c.split(".", 1)) for c in columns]
        variables = [v for outs, _, _ in plan.values() for v in outs]
        io = []
        for name, (outs, factors, offsets) in plan.items():
            fmu = self.slaves[name].fmu
            io.append((raw(fmu, "fmi2GetReal"), fmu.component, *self.slaves[name].real_io(outs),
                       tuple(zip(factors, offsets))))

        def sample():
            values = []
            for get, comp, vrs, buf, n, transforms in io:
                get(comp, vrs, n, buf)
                values.extend([f * x + o for x, (f, o) in zip(buf, transforms)])
            if not -math.inf < sum(values) < math.inf:
                self._non_finite_sample(ports, variables, values)
            return values
        return sample

    def _non_finite_sample(self, ports, variables, values):
        for (instance, port), variable, x in zip(ports, variables, values):
            if not math.isfinite(x):
                non_finite(instance, [(port, variable)], [x], self.time)


_DO_STEPS = (FixedStepAlgorithm.do_step.__code__, AdaptiveStepAlgorithm.do_step.__code__)
_SAMPLE = next(c for c in Execution._sampler.__code__.co_consts if getattr(c, "co_name", None) == "sample")


def fmu_call_of(frame) -> tuple[str, str] | None:
    """The FMU call a thread is in, from its frame (sys._current_frames()) outwards: (instance,
    FMI function), or None when it is in none of an execution's FMU calls. Read from the frames'
    code and locals alone (nothing is recorded while a run goes on): the algorithm's step, the
    exchange's generated lines (its FMU_CALLS), the sampler, and fmpy's calls (instantiation,
    initialisation, states, termination)."""
    found = fmu_call_in(frame)
    return found[1:] if found is not None else None


def fmu_call_in(frame):
    """(the frame that makes the FMU call, instance, FMI function) or None: fmu_call_of with the
    frame, whose identity tells one call from the next (a pythonfmu FMU's own Python frames
    change inside one call)."""
    while frame is not None:
        code = frame.f_code
        if code in _DO_STEPS:
            return frame, frame.f_locals.get("name"), "fmi2DoStep"
        if code.co_filename == "<exchange>":
            call = frame.f_globals.get("FMU_CALLS", {}).get(frame.f_lineno)
            return (frame, *call) if call is not None else None
        if code is _SAMPLE:
            local = frame.f_locals
            execution, comp = local.get("self"), local.get("comp")
            names = [n for n, s in getattr(execution, "slaves", {}).items() if s.fmu is not None and s.fmu.component is comp]
            return frame, (names[0] if names else "?"), "fmi2GetReal"
        if code.co_name == "_call" and "fmpy" in code.co_filename:
            local = frame.f_locals
            return frame, getattr(local.get("self"), "instanceName", "?"), local.get("fname", "?")
        frame = frame.f_back
    return None
