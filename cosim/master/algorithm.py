"""How time advances: the fixed-step Jacobi algorithm.

At t_k every connected output is read and written to its inputs (with the connections' linear
transformations and the manipulators' values at t_k), then every instance steps from t_k to
t_k + h. Nothing is extrapolated here: an FMU that needs smooth inputs inside a step
extrapolates them itself from the samples it receives.
"""
from __future__ import annotations

import math
from time import perf_counter as wallclock_now

from .errors import FmuCallFailed, StopRun, UserError

_INF = math.inf


def _affine(expr: str, factor: float, offset: float) -> str:
    out = expr if factor == 1.0 else f"{factor!r} * {expr}"
    return out if offset == 0.0 else f"({out} + {offset!r})"


def raw(fmu, name):
    """The FMU's C function itself (argtypes set by fmpy), without fmpy's per-call wrapper."""
    return getattr(fmu.dll, name)


class FixedStepAlgorithm:
    """Jacobi stepping with a constant macro step h."""

    name = "fixed-step Jacobi"

    def __init__(self, step: float):
        if not step > 0:
            raise UserError("numerics", "step", f"macro step must be > 0 s, got {step!r}", "give e.g. 0.001")
        self.h = step

    def macro_steps(self, ticks: int) -> int:
        return ticks

    def setup(self, system, slaves: dict, manipulators):
        """Prepare the exchange and the steppers once the instances exist (the hot path
        afterwards only copies floats and calls the FMI functions)."""
        self.exchange = _compile_exchange(system, slaves, manipulators)
        self._steppers = [(name, raw(s.fmu, "fmi2DoStep"), s.fmu.component) for name, s in slaves.items()]

    def do_step(self, t: float):
        h = self.h
        for name, do_step, comp in self._steppers:
            status = do_step(comp, t, h, 1)
            if status > 1:                     # fmi2Discard or worse: the step did not happen
                raise FmuCallFailed(name, "fmi2DoStep", status)


def _compile_exchange(system, slaves, manipulators, predict=None):
    """exchange(t): read every connected output, write every connected or manipulated input.

    Generated as straight-line code (one statement per input, the linear transformation folded
    into constants): the exchange is most of the master's own time per macro step, and a loop
    over link tuples costs twice as much. Every output read is checked finite (one C-level sum
    per FMU): a NaN must stop the run naming the FMU that produced it, not the one it reaches.
    FMU_CALLS maps each line that calls an FMU to (instance, call), for execution.fmu_call_of.
    predict(t, buffers), where given, replaces the outputs just read (every source's buffer, in
    order) by the values the inputs are to get (the adaptive master's extrapolation).
    """
    calls = {}
    env = {"FmuCallFailed": FmuCallFailed, "non_finite": non_finite, "INF": _INF, "FMU_CALLS": calls}
    lines = ["def exchange(t):"]
    sources = {}                                   # slave -> [fmu output]
    for c in system.connections:
        var = system.instances[c.source[0]].port(c.source[1]).variable
        names = sources.setdefault(c.source[0], [])
        if var not in names:
            names.append(var)
    for i, (name, names) in enumerate(sources.items()):
        fmu = slaves[name].fmu
        env[f"get{i}"], env[f"c{i}"] = raw(fmu, "fmi2GetReal"), fmu.component
        env[f"vr{i}"], env[f"b{i}"], n = slaves[name].real_io(names)
        env[f"names{i}"] = [system.instances[name].port_of_variable(v) for v in names]
        calls[len(lines) + 1] = (name, "fmi2GetReal")
        lines.append(f"    if (s := get{i}(c{i}, vr{i}, {n}, b{i})) > 1: raise FmuCallFailed('{name}', 'fmi2GetReal', s)")
        lines.append(f"    if not -INF < sum(b{i}) < INF: non_finite('{name}', names{i}, b{i}, t)")
    if predict is not None:
        env["predict"] = predict
        lines.append(f"    predict(t, [{', '.join(f'b{i}' for i in range(len(sources)))}])")
    terms = {}                                     # (slave, fmu input) -> [expression]
    src_index = {s: {v: i for i, v in enumerate(vs)} for s, vs in sources.items()}
    src_buf = {s: f"b{i}" for i, s in enumerate(sources)}
    for c in system.connections:
        sp = system.instances[c.source[0]].port(c.source[1])
        tp = system.instances[c.target[0]].port(c.target[1])
        a, b = tp.factor * sp.factor, tp.factor * sp.offset + tp.offset
        ref = f"{src_buf[c.source[0]]}[{src_index[c.source[0]][sp.variable]}]"
        terms.setdefault((c.target[0], tp.variable), []).append(_affine(ref, a, b))
    for j, m in enumerate(manipulators):
        tp = system.instances[m.instance].port(m.port)
        env[f"m{j}"] = m.value
        terms.setdefault((m.instance, tp.variable), []).append(_affine(f"m{j}(t)", tp.factor, tp.offset))
    targets = {}
    for (name, var), expr in terms.items():
        targets.setdefault(name, []).append((var, " + ".join(expr)))
    for i, (name, items) in enumerate(targets.items()):
        fmu = slaves[name].fmu
        env[f"set{i}"], env[f"d{i}"] = raw(fmu, "fmi2SetReal"), fmu.component
        env[f"wr{i}"], env[f"w{i}"], n = slaves[name].real_io([var for var, _ in items])
        lines += [f"    w{i}[{k}] = {expr}" for k, (_, expr) in enumerate(items)]
        calls[len(lines) + 1] = (name, "fmi2SetReal")
        lines.append(f"    if (s := set{i}(d{i}, wr{i}, {n}, w{i})) > 1: raise FmuCallFailed('{name}', 'fmi2SetReal', s)")
    if len(lines) == 1:
        lines.append("    pass")
    exec(compile("\n".join(lines), "<exchange>", "exec"), env)
    return env["exchange"]


def non_finite(instance: str, ports: list, values, t: float):
    """Stop the run ("failed") naming the instance, the port and the time of the first value
    that is NaN or infinite; nothing when every value is finite (a sum that overflowed)."""
    for (port, variable), x in zip(ports, values):
        if not math.isfinite(x):
            name = port if port == variable else f"{port} (FMU variable {variable})"
            raise StopRun("failed", f"t = {t:.4f} s: {instance}: output {name} is {x}: the FMU diverged "
                          "or is broken; no later value was recorded")


class AdaptiveStepAlgorithm:
    """Jacobi stepping whose macro step follows an estimate of the coupling error.

    The error estimate of a macro step from t_k to t_k + H is each connected output's defect
    against the line through its last two accepted samples, the line an FMU that extrapolates
    its inputs linearly (or a higher order hold) follows inside the step:
        d = y(t_k + H) - [y(t_k) + (y(t_k) - y(t_k-1)) H / H_k-1],   d ~ H^2 y''
    in units of the signal's peak so far (|y| of every accepted sample; the FMI nominal as its
    floor), and err = max |d| / (tolerance * peak) over the connections: err <= 1 is accepted.

    The steps are a ladder that fits the output interval: top = output_interval / m (m the
    fewest steps per interval within max_step), halved down to min_step. Every step ends on a
    whole multiple of itself, so that every output point is a step end (outputs are recorded,
    never interpolated) and each FMU sees a handful of distinct steps (an FMU may discretise
    anew whenever the step changes). The execution counts time in ticks of the smallest step.

    Controller (a PI controller on the log step, quantised to the rungs, flipped between two
    rungs: 1167 step changes in dlc_80, and each change costs our driver FMU ~1 ms, 10 ms before
    its discretisations were cached; this one changed 885 times in the same case): halve the next step when err > SHRINK,
    double it (one rung, where it ends on its own multiple) after GROW_AFTER accepted steps in
    a row whose error at twice the step, 4 err, stays below GROW. A step with err > 1 is rolled
    back through the FMUs' state (fmi2GetFMUstate / fmi2SetFMUstate, in memory) and taken again
    at half the step, down to min_step. The state is saved only before a step whose error,
    predicted from the last, exceeds RISK (a save of our driver FMU costs ~1 ms, ~10 macro
    steps). Where an FMU cannot get and set its state, a step above the tolerance is kept and
    the next one halved (rollback is off, and `notice` says so).
    """

    name = "adaptive Jacobi"
    SHRINK, GROW = 0.5, 0.25           # halve above SHRINK; double when twice the step stays below GROW
    GROW_AFTER = 3
    RISK = 0.5                         # predicted err above which the state is saved before the step
    RUNGS = 5                          # default min_step: the top rung / 2^(RUNGS - 1)

    def __init__(self, tolerance: float, max_step: float, output_interval: float, min_step: float | None = None,
                 record_steps: bool = False):
        for field, value in (("tolerance", tolerance), ("max_step", max_step), ("output_interval", output_interval)):
            if not (isinstance(value, (int, float)) and 0 < value < _INF):
                raise UserError("numerics", field, f"must be a finite number > 0, got {value!r}",
                                "give e.g. --tolerance 1e-3")
        per_interval = max(1, math.ceil(output_interval / max_step - 1e-9))
        top = output_interval / per_interval
        rungs = self.RUNGS if min_step is None else max(1, 1 + int(math.floor(math.log2(top / min_step) + 1e-9)))
        self.tolerance, self.top = float(tolerance), top
        self.h = top / 2 ** (rungs - 1)            # the tick: the smallest step; Execution's time = k * h
        self.max_ticks = 2 ** (rungs - 1)
        self.ticks = 1                             # the step now, in ticks; it starts at the smallest
        self.accepted = self.rejected = 0
        self.steps_taken = [] if record_steps else None    # (t_k, H, err) of every accepted step, if asked
        self._smallest = self._largest = None
        self.rollback, self.notice = True, ""
        self.save_seconds = 0.0                    # wall time of the state saves and restores
        self.restores = 0

    def setup(self, system, slaves: dict, manipulators):
        self.exchange = _compile_exchange(system, slaves, manipulators)
        self._steppers = [(name, raw(s.fmu, "fmi2DoStep"), s.fmu.component) for name, s in slaves.items()]
        fixed = [name for name, s in slaves.items() if not s.md.coSimulation.canHandleVariableCommunicationStepSize]
        if fixed:
            raise UserError(str(slaves[fixed[0]].path), fixed[0], "the FMU does not declare "
                            "canHandleVariableCommunicationStepSize", "run it with the fixed-step algorithm")
        no_state = [name for name, s in slaves.items() if not s.md.coSimulation.canGetAndSetFMUstate]
        if no_state:
            self.rollback = False
            self.notice = (f"adaptive step without rollback: {', '.join(no_state)} cannot get and set its FMU state; "
                           "a step above the tolerance is kept and the next one halved")
        self._reader, self._scale = _connected_outputs(system, slaves)
        self._peak = list(self._scale)
        self._y1 = self._y0 = None                 # the connected outputs at t_k and t_k-1
        self._h_prev, self._err_prev, self._grow = None, 1.0, 0
        self._slaves = slaves

    def macro_steps(self, ticks: int) -> int:
        return self.accepted + self.rejected

    def do_step(self, t: float):
        h = self.ticks * self.h
        for name, do_step, comp in self._steppers:
            status = do_step(comp, t, h, 1)
            if status > 1:                     # fmi2Discard or worse: the step did not happen
                raise FmuCallFailed(name, "fmi2DoStep", status)

    def advance(self, execution):
        """One accepted macro step of the execution from its time (rejected ones rolled back)."""
        k, t = execution.k, execution.time
        if self._y1 is None:
            self._y1 = self._reader()
        self.ticks = min(self.ticks, execution.k_end - k)
        # the state is saved only before a step whose error, predicted from the last one (err ~ H^2),
        # may exceed the tolerance: a save of our driver FMU costs as much as ~10 macro steps
        risky = self._err_prev * (self.ticks * self.h / (self._h_prev or self.h)) ** 2 > self.RISK
        saved = self._save() if self.rollback and risky else None
        try:
            while True:
                self.do_step(t)
                y = self._reader()
                err = self._error(y)
                if err <= 1.0 or self.ticks == 1 or saved is None:
                    break
                self.rejected += 1
                self._restore(saved)
                self.ticks //= 2
        finally:
            if saved is not None:
                for slave, state in saved:
                    slave.fmu.freeFMUstate(state)
        self._accept(t, y, err, k)
        execution.k = k + self._taken
        execution.after_step()

    def _accept(self, t, y, err, k):
        h = self.ticks * self.h
        self.accepted += 1
        self._taken = self.ticks
        if self.steps_taken is not None:
            self.steps_taken.append((t, h, err))
        self._smallest = h if self._smallest is None else min(self._smallest, h)
        self._largest = h if self._largest is None else max(self._largest, h)
        self._y0, self._y1, self._h_prev = self._y1, y, h
        self._peak = [max(p, abs(v)) for p, v in zip(self._peak, y)]
        self._err_prev = err
        if err > self.SHRINK:                          # predicted above the tolerance at this step
            self.ticks = max(1, self.ticks // 2)
            self._grow = 0
        elif err * 4.0 < self.GROW and self.ticks < self.max_ticks:     # err ~ H^2: x4 at twice the step
            self._grow += 1
            end = k + self.ticks                        # a doubled step must end on its own multiple
            if self._grow >= self.GROW_AFTER and end % (2 * self.ticks) == 0:
                self.ticks *= 2
                self._grow = 0
        else:
            self._grow = 0

    def _error(self, y) -> float:
        """err of the step just taken (y: the connected outputs at its end); 0 without two samples."""
        y0, y1 = self._y0, self._y1
        if y0 is None:
            return 0.0
        ratio = self.ticks * self.h / self._h_prev
        worst = 0.0
        for a, b, c, peak in zip(y0, y1, y, self._peak):
            d = abs(c - b - (b - a) * ratio) / max(peak, abs(c))
            if d > worst:
                worst = d
        return worst / self.tolerance

    def _save(self):
        start = wallclock_now()
        saved = [(s, s.fmu.getFMUstate()) for s in self._slaves.values()]
        self.save_seconds += wallclock_now() - start
        return saved

    def _restore(self, saved):
        start = wallclock_now()
        for slave, state in saved:
            slave.fmu.setFMUstate(state)
        self.restores += 1
        self.save_seconds += wallclock_now() - start

    def describe(self) -> dict:
        """What the run's summary records of the steps taken."""
        return {"tolerance": self.tolerance, "macro_steps": self.accepted + self.rejected,
                "accepted": self.accepted, "rejected": self.rejected,
                "min_step_taken": self._smallest, "max_step_taken": self._largest,
                "step_ladder": [self.top / 2 ** j for j in range(int(math.log2(self.max_ticks)) + 1)],
                "rollback": self.rollback, "state_save_restore_seconds": round(self.save_seconds, 4)}


def _connected_outputs(system, slaves):
    """(read(): the list of every connected output's value, their floors for the peak): the
    FMI nominal of each variable, or 1e-9 where none is declared."""
    sources = {}
    for c in system.connections:
        var = system.instances[c.source[0]].port(c.source[1]).variable
        names = sources.setdefault(c.source[0], [])
        if var not in names:
            names.append(var)
    io, floors = [], []
    for name, names in sources.items():
        fmu = slaves[name].fmu
        io.append((raw(fmu, "fmi2GetReal"), fmu.component, *slaves[name].real_io(names)))
        for v in names:
            nominal = getattr(slaves[name].variables[v], "nominal", None)
            floors.append(abs(float(nominal)) if nominal not in (None, "") else 1e-9)

    def read():
        values = []
        for get, comp, vrs, buf, n in io:
            get(comp, vrs, n, buf)
            values.extend(buf)
        return values
    return read, floors
