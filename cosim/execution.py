"""The fixed-step co-simulation (Jacobi): exchange at t_k, apply manipulators, observe, step all.

Each FMU receives its inputs sampled at t_k and extrapolates them inside the step itself
(SPEC H1). The loop below is the hot path: buffers and links are prepared once, the
loop only copies floats and calls the FMI functions.
"""
from __future__ import annotations

import time as wallclock
from dataclasses import dataclass

from .errors import RunDiverged, UserError
from .slave import Slave
from .system import VEHICLE_INPUTS, VEHICLE_OUTPUTS, SystemStructure


class FmuCallFailed(Exception):
    """An FMI call returned fmi2Error or worse; args: (instance name, function)."""


def _affine(expr: str, factor: float, offset: float) -> str:
    out = expr if factor == 1.0 else f"{factor!r} * {expr}"
    return out if offset == 0.0 else f"({out} + {offset!r})"


def _raw(fmu, name):
    """The FMU's C function itself (argtypes set by fmpy), without fmpy's per-call wrapper."""
    return getattr(fmu.dll, name)


@dataclass
class RunResult:
    status: str            # ok | uncontrollable | failed
    message: str
    t_end: float
    wall_seconds: float
    steps: int


class Execution:
    def __init__(self, system: SystemStructure, step: float, duration: float,
                 manipulators=(), output_interval: float | None = None):
        self.system, self.h, self.duration = system, step, duration
        self.manipulators = list(manipulators)
        self.every = max(1, int(round((output_interval or step) / step)))
        self.slaves = {name: Slave(name, inst.fmu, inst.where) for name, inst in system.instances.items()}
        self._check_ports()

    # -- set-up -----------------------------------------------------------------------
    def _check_ports(self):
        """Every connected or manipulated port must exist with the right causality."""
        for c in self.system.connections:
            self._resolve(*c.source, ("output",))
            self._resolve(*c.target, ("input",))
        for m in self.manipulators:
            self._resolve(m.instance, m.port, ("input",))
        for canonical in VEHICLE_INPUTS:        # the recorder, metrics and plots use them all
            self._resolve("vehicle", canonical, ("input",))
        for canonical in VEHICLE_OUTPUTS:
            self._resolve("vehicle", canonical, ("output",))

    def check_start_values(self, start_values: dict):
        """Every start value names a parameter or input of its FMU and fits its type."""
        for inst_name, values in start_values.items():
            slave, where = self.slaves[inst_name], self.system.instances[inst_name].where
            for name, value in values.items():
                v = slave.variable(name, ("parameter", "input"), where, f"{inst_name}.{name}")
                ok = {"Real": isinstance(value, (int, float)) and not isinstance(value, bool),
                      "Integer": isinstance(value, int) and not isinstance(value, bool),
                      "Enumeration": isinstance(value, int) and not isinstance(value, bool),
                      "Boolean": isinstance(value, bool),
                      "String": isinstance(value, str)}.get(v.type, True)
                if not ok:
                    raise UserError(where, f"{inst_name}.{name}", f"{value!r} is not a {v.type}",
                                    f"give a {v.type} value (FMU variable of {slave.path.name})")

    def _resolve(self, inst_name, canonical, causality):
        inst = self.system.instances[inst_name]
        port = inst.port(canonical)
        field = f"{inst_name}.ports.{canonical}" if inst.ports else f"{inst_name}.{canonical}"
        self.slaves[inst_name].variable(port.variable, causality, inst.where, field)
        return port

    def recorded_columns(self):
        """(column names, per slave: fmu output names, factors, offsets) for the recorder."""
        columns, plan = [], {}
        for name, inst in self.system.instances.items():
            canonical_of = {p.variable: (canon, p) for canon, p in inst.ports.items()}
            outs = self.slaves[name].outputs()
            factors, offsets = [], []
            for var in outs:
                canon, p = canonical_of.get(var, (var, None))
                columns.append(f"{name}.{canon}")
                factors.append(p.factor if p else 1.0)
                offsets.append(p.offset if p else 0.0)
            plan[name] = (outs, factors, offsets)
        return columns, plan

    def _compile_exchange(self):
        """exchange(t): read every connected output, write every connected or manipulated input.

        Generated once per run as straight-line code (one statement per input, the linear
        transformation folded into constants): the exchange is most of the master's own time
        per macro step, and a loop over link tuples costs twice as much.
        """
        env, lines = {"FmuCallFailed": FmuCallFailed}, ["def exchange(t):"]
        sources = {}                                   # (slave, fmu output) -> expression
        for c in self.system.connections:
            sources.setdefault(c.source[0], [])
            var = self.system.instances[c.source[0]].port(c.source[1]).variable
            if var not in sources[c.source[0]]:
                sources[c.source[0]].append(var)
        for i, (name, names) in enumerate(sources.items()):
            fmu = self.slaves[name].fmu
            env[f"get{i}"], env[f"c{i}"] = _raw(fmu, "fmi2GetReal"), fmu.component
            env[f"vr{i}"], env[f"b{i}"], n = self.slaves[name].real_io(names)
            lines.append(f"    if get{i}(c{i}, vr{i}, {n}, b{i}) > 1: raise FmuCallFailed('{name}', 'fmi2GetReal')")
        terms = {}                                     # (slave, fmu input) -> [expression]
        src_index = {s: {v: i for i, v in enumerate(vs)} for s, vs in sources.items()}
        src_buf = {s: f"b{i}" for i, s in enumerate(sources)}
        for c in self.system.connections:
            sp = self.system.instances[c.source[0]].port(c.source[1])
            tp = self.system.instances[c.target[0]].port(c.target[1])
            a, b = tp.factor * sp.factor, tp.factor * sp.offset + tp.offset
            ref = f"{src_buf[c.source[0]]}[{src_index[c.source[0]][sp.variable]}]"
            terms.setdefault((c.target[0], tp.variable), []).append(_affine(ref, a, b))
        for j, m in enumerate(self.manipulators):
            tp = self.system.instances[m.instance].port(m.port)
            env[f"m{j}"] = m.value
            terms.setdefault((m.instance, tp.variable), []).append(_affine(f"m{j}(t)", tp.factor, tp.offset))
        targets = {}
        for (name, var), expr in terms.items():
            targets.setdefault(name, []).append((var, " + ".join(expr)))
        for i, (name, items) in enumerate(targets.items()):
            fmu = self.slaves[name].fmu
            env[f"set{i}"], env[f"d{i}"] = _raw(fmu, "fmi2SetReal"), fmu.component
            env[f"wr{i}"], env[f"w{i}"], n = self.slaves[name].real_io([var for var, _ in items])
            lines += [f"    w{i}[{k}] = {expr}" for k, (_, expr) in enumerate(items)]
            lines.append(f"    if set{i}(d{i}, wr{i}, {n}, w{i}) > 1: raise FmuCallFailed('{name}', 'fmi2SetReal')")
        exec(compile("\n".join(lines), "<exchange>", "exec"), env)
        return env["exchange"]

    def _sampler(self):
        """sample(): every output of every instance, canonical names' transformations applied."""
        _, plan = self.recorded_columns()
        io = []
        for name, (outs, factors, offsets) in plan.items():
            fmu = self.slaves[name].fmu
            io.append((_raw(fmu, "fmi2GetReal"), fmu.component, *self.slaves[name].real_io(outs),
                       tuple(zip(factors, offsets))))

        def sample():
            values = []
            for get, comp, vrs, buf, n, transforms in io:
                get(comp, vrs, n, buf)
                values.extend([f * x + o for x, (f, o) in zip(buf, transforms)])
            return values
        return sample

    # -- the run ------------------------------------------------------------------------
    def run(self, start_values: dict, observers=(), record=None) -> RunResult:
        """start_values: instance -> {variable: value}; record(t, values) per output sample."""
        h, n_steps = self.h, int(round(self.duration / self.h))
        t0 = wallclock.perf_counter()
        k = 0
        try:
            for slave in self.slaves.values():
                slave.instantiate()
            for name, slave in self.slaves.items():
                slave.initialise(start_values.get(name, {}), self.system.instances[name].where)
            exchange, sample = self._compile_exchange(), self._sampler()
            steppers = [(name, _raw(s.fmu, "fmi2DoStep"), s.fmu.component) for name, s in self.slaves.items()]
            for k in range(n_steps + 1):
                t = k * h
                exchange(t)
                if k % self.every == 0:
                    values = sample()
                    if record is not None:
                        record(t, values)
                    for obs in observers:
                        obs.observe(t, values)
                if k == n_steps:
                    break
                for name, do_step, comp in steppers:
                    if do_step(comp, t, h, 1) > 1:
                        raise FmuCallFailed(name, "fmi2DoStep")
            return RunResult("ok", "", n_steps * h, wallclock.perf_counter() - t0, n_steps)
        except RunDiverged as err:
            return RunResult("uncontrollable", str(err), k * h, wallclock.perf_counter() - t0, k)
        except UserError:
            raise
        except Exception as err:            # an FMU refused a call: report its own message
            if isinstance(err, FmuCallFailed):
                self.slaves[err.args[0]].healthy = False
            slaves = list(self.slaves.values())
            culprit = next((s for s in slaves if any(st >= 3 for st, _ in s.messages)), None) or \
                next((s for s in slaves if s.messages), None)
            detail = f"{culprit.name}: {culprit.first_error()}" if culprit else str(err)
            return RunResult("failed", f"t = {k * h:.4f} s: {detail}", k * h,
                             wallclock.perf_counter() - t0, k)
        finally:
            for slave in self.slaves.values():
                slave.close()
