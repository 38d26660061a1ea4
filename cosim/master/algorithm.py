"""How time advances: the fixed-step Jacobi algorithm.

At t_k every connected output is read and written to its inputs (with the connections' linear
transformations and the manipulators' values at t_k), then every instance steps from t_k to
t_k + h. Nothing is extrapolated here: an FMU that needs smooth inputs inside a step
extrapolates them itself from the samples it receives.
"""
from __future__ import annotations

import math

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


def _compile_exchange(system, slaves, manipulators):
    """exchange(t): read every connected output, write every connected or manipulated input.

    Generated as straight-line code (one statement per input, the linear transformation folded
    into constants): the exchange is most of the master's own time per macro step, and a loop
    over link tuples costs twice as much. Every output read is checked finite (one C-level sum
    per FMU): a NaN must stop the run naming the FMU that produced it, not the one it reaches.
    FMU_CALLS maps each line that calls an FMU to (instance, call), for execution.fmu_call_of.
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
