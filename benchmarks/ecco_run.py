#!/usr/bin/env python
"""libcosim's ECCO algorithm on an SSP exported by `cosim export`, through libcosimpy.

    python benchmarks/ecco_run.py SSP T_END ABS_TOLERANCE [--rel-tolerance R]

Run by benchmarks/work_precision.py in its own process (a C++ master loading our pythonfmu
FMUs). libcosimpy cannot run an SSP with an algorithm of one's choice (from_ssp_file makes a
fixed-step execution), so the system is rebuilt from the SSP through the API: every component
a local slave, its SSD start values as initial values, every connection a real connection.
The power bond is the hand on the wheel (driver: output T_hand, input sw_rate; steering:
output sw_rate, input T_hand), the one bond whose two sides are an effort and a flow. The rack
bond is not one in libcosim's sense (the steering gives the vehicle an angle, not a rate).
ABS_TOLERANCE is ECCO's absolute tolerance on the energy residual of a step [J]. Its relative
tolerance (default 0) is relative to the largest residual itself, not to the energy transmitted
(libcosim's ecco_algorithm.cpp: energy_level = max residual x dt): it only caps the error
measure at 1 / rel. Step 1 ms to start, 0.1 to 4 ms (the largest stable step). Prints one JSON line: the time and vehicle.Y, driver.T_hand after
every macro step, the macro steps and the CPU time of the simulation.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RECORDED = (("vehicle", "Y"), ("driver", "T_hand"))
BOND = (("driver", "T_hand", "sw_rate"), ("steering", "sw_rate", "T_hand"))   # (instance, output, input)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("ssp")
    parser.add_argument("t_end", type=float)
    parser.add_argument("abs_tolerance", type=float)
    parser.add_argument("--rel-tolerance", type=float, default=0.0)
    args = parser.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    from libcosimpy.CosimAlgorithm import CosimAlgorithm, EccoParams
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimSlave import CosimLocalSlave
    from cosim.master.ssp.read import read_ssp

    log_output_level(CosimLogLevel.ERROR)
    model = read_ssp(args.ssp)
    max_step = model.experiment.max_stable_step or 4e-3
    # libcosimpy's default change rates (0.01 to 0.2) only ever shrink the step: here it may shrink
    # fivefold or grow by half per step
    params = EccoParams(step_size=1e-3, min_step_size=1e-4, max_step_size=max_step, min_change_rate=0.2, max_change_rate=1.5,
                        abs_tolerance=args.abs_tolerance, rel_tolerance=args.rel_tolerance)
    algorithm = CosimAlgorithm.create_ecco_algorithm(params)
    ex = CosimExecution.from_algorithm(algorithm)
    index, refs = {}, {}
    for name, inst in model.system.instances.items():
        if inst.ports:
            raise SystemExit(f"ecco_run: {args.ssp}: {name} has port transformations, which this runner does not map")
        index[name] = ex.add_local_slave(CosimLocalSlave(fmu_path=str(inst.fmu), instance_name=name))
        variables = {v.name.decode(): v for v in ex.slave_variables(index[name])}
        refs[name] = {n: v.reference for n, v in variables.items()}
        for var, value in inst.start_values.items():
            if var not in refs[name]:          # libcosim lists no Enumeration variables
                print(f"ecco_run: {name}.{var} = {value!r} not set: libcosim does not list it", file=sys.stderr)
                continue
            setter = {bool: ex.boolean_initial_value, int: ex.integer_initial_value,
                      float: ex.real_initial_value, str: ex.string_initial_value}[type(value)]
            setter(index[name], refs[name][var], value)
    for c in model.system.connections:
        (src, out), (dst, inp) = c.source, c.target
        ex.connect_real_variables(index[src], refs[src][out], index[dst], refs[dst][inp])
    (a, a_out, a_in), (b, b_out, b_in) = BOND
    if algorithm.add_power_bond(index[a], refs[a][a_out], refs[a][a_in], index[b], refs[b][b_out], refs[b][b_in]) != 0:
        raise SystemExit("ecco_run: libcosim refused the power bond")
    from libcosimpy.CosimObserver import CosimObserver
    observer = CosimObserver.create_last_value()
    ex.add_observer(observer=observer)
    times, series, steps = [], {f"{i}.{v}": [] for i, v in RECORDED}, 0
    t_end_ns = int(round(args.t_end * 1e9))
    start = time.process_time()
    while ex.status().current_time < t_end_ns:
        if not ex.step():
            raise SystemExit(f"ecco_run: libcosim failed at t = {ex.status().current_time * 1e-9:.4f} s")
        steps += 1
        times.append(ex.status().current_time * 1e-9)
        for inst, var in RECORDED:
            series[f"{inst}.{var}"].append(observer.last_real_values(index[inst], [refs[inst][var]])[0])
    cpu = time.process_time() - start
    print(json.dumps({"time": times, **series, "macro_steps": steps, "cpu_s": cpu}))


if __name__ == "__main__":
    main()
