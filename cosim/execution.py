"""The fixed-step co-simulation (Jacobi): exchange at t_k, apply manipulators, observe, step all.

Each FMU receives its inputs sampled at t_k and extrapolates them inside the step itself
(SPEC H1). The loop below is the hot path: buffers and links are prepared once, the
loop only copies floats and calls the FMI functions.
"""
from __future__ import annotations

import time as wallclock
from dataclasses import dataclass

from fmpy.fmi2 import fmi2Real

from .errors import RunDiverged, UserError
from .slave import Slave
from .system import VEHICLE_INPUTS, VEHICLE_OUTPUTS, SystemStructure


class FmuCallFailed(Exception):
    """An FMI call returned fmi2Error or worse."""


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

    def _links(self):
        """Per target slave: input buffers and (source buffer, index, factor, offset) links."""
        reads = {}            # slave -> list of fmu output names
        for c in self.system.connections:
            port = self.system.instances[c.source[0]].port(c.source[1])
            names = reads.setdefault(c.source[0], [])
            if port.variable not in names:
                names.append(port.variable)
        read_io = {s: self.slaves[s].real_io(names) for s, names in reads.items()}
        targets = {}          # slave -> {fmu input: [links]}
        for c in self.system.connections:
            sp = self.system.instances[c.source[0]].port(c.source[1])
            tp = self.system.instances[c.target[0]].port(c.target[1])
            idx = reads[c.source[0]].index(sp.variable)
            link = (read_io[c.source[0]][1], idx, tp.factor * sp.factor, tp.factor * sp.offset + tp.offset)
            targets.setdefault(c.target[0], {}).setdefault(tp.variable, []).append(link)
        manip = {}
        for m in self.manipulators:
            tp = self.system.instances[m.instance].port(m.port)
            targets.setdefault(m.instance, {}).setdefault(tp.variable, [])
            manip.setdefault((m.instance, tp.variable), []).append((m, tp.factor, tp.offset))
        write_io = []
        for s, inputs in targets.items():
            names = list(inputs)
            vrs, buf, n = self.slaves[s].real_io(names)
            links = [inputs[x] for x in names]
            manips = [manip.get((s, x), []) for x in names]
            write_io.append((self.slaves[s].fmu, vrs, buf, n, links, manips))
        return [(_raw(self.slaves[s].fmu, "fmi2GetReal"), self.slaves[s].fmu.component, *io)
                for s, io in read_io.items()], \
            [(_raw(fmu, "fmi2SetReal"), fmu.component, *rest) for fmu, *rest in write_io]

    # -- the run ------------------------------------------------------------------------
    def run(self, start_values: dict, observers=(), record=None) -> RunResult:
        """start_values: instance -> {variable: value}; record(t, values) per output sample."""
        h, n_steps = self.h, int(round(self.duration / self.h))
        t0 = wallclock.perf_counter()
        k = 0
        try:
            for name, slave in self.slaves.items():
                slave.instantiate()
            for name, slave in self.slaves.items():
                slave.initialise(start_values.get(name, {}), self.system.instances[name].where)
            reads, writes = self._links()
            _, plan = self.recorded_columns()
            rec_io = []
            for name, (outs, factors, offsets) in plan.items():
                fmu = self.slaves[name].fmu
                rec_io.append((_raw(fmu, "fmi2GetReal"), fmu.component,
                               *self.slaves[name].real_io(outs), factors, offsets))
            steppers = [(name, _raw(s.fmu, "fmi2DoStep"), s.fmu.component) for name, s in self.slaves.items()]
            for k in range(n_steps + 1):
                t = k * h
                for get, comp, vrs, buf, n in reads:
                    if get(comp, vrs, n, buf) > 1:
                        raise FmuCallFailed("fmi2GetReal")
                for set_, comp, vrs, buf, n, links, manips in writes:
                    for i in range(n):
                        v = 0.0
                        for src, j, a, b in links[i]:
                            v += a * src[j] + b
                        for m, a, b in manips[i]:
                            v += a * m.value(t) + b
                        buf[i] = v
                    if set_(comp, vrs, n, buf) > 1:
                        raise FmuCallFailed("fmi2SetReal")
                if k % self.every == 0:
                    values = []
                    for get, comp, vrs, buf, n, factors, offsets in rec_io:
                        get(comp, vrs, n, buf)
                        values.extend(f * x + o for x, f, o in zip(buf, factors, offsets))
                    if record is not None:
                        record(t, values)
                    for obs in observers:
                        obs.observe(t, values)
                if k == n_steps:
                    break
                for name, do_step, comp in steppers:
                    if do_step(comp, t, h, 1) > 1:
                        raise FmuCallFailed(f"{name}: fmi2DoStep")
            return RunResult("ok", "", n_steps * h, wallclock.perf_counter() - t0, n_steps)
        except RunDiverged as err:
            return RunResult("uncontrollable", str(err), k * h, wallclock.perf_counter() - t0, k)
        except UserError:
            raise
        except Exception as err:            # an FMU refused a call: report its own message
            culprit = next((s for s in self.slaves.values() if s.messages), None)
            detail = f"{culprit.name}: {culprit.last_error()}" if culprit else str(err)
            return RunResult("failed", f"t = {k * h:.4f} s: {detail}", k * h,
                             wallclock.perf_counter() - t0, k)
        finally:
            for slave in self.slaves.values():
                slave.close()
