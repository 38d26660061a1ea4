#!/usr/bin/env python
"""Instructions per macro step of dlc_80 at 1 ms, counted by valgrind (callgrind): ours, the
FMI-call floor and the physics alone, reproducible to a fraction of a percent on a machine whose
speed swings 2x between rounds (bench_cosim.py's wall times).

    python benchmarks/bench_instructions.py [--fmus DIR] [--steps N] [--json FILE]

Each configuration runs in its own process under `valgrind --tool=callgrind`, once for WARM_UP
steps and once for WARM_UP + N; the difference / N is its count per macro step, free of
start-up, imports, set-up and the first step (where the FMUs discretise their blocks).
PYTHONHASHSEED=0 and OPENBLAS_NUM_THREADS=1 make the counts repeatable.

  ours     cosim.master.Execution stepping our three FMUs (bench_cosim's system (1a))
  floor    the same Execution stepping three trivial pythonfmu FMUs with our ports (2)
  floor'   the same, trivial FMUs with ThinSlave's get_real/set_real (2')
  physics  DriverStepper, SteeringStepper and VehicleStepper of nms_models coupled directly in
           one Python loop (no FMI, no master, no wrapper): what our models cost by themselves

Instructions are not time: code that misses the caches more (numpy calls) takes longer per
instruction, so wall ratios run higher than these. They measure what a change of code changes.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
STEP = 1e-3
WARM_UP = 100
CONFIGS = ("ours", "floor", "floor'", "physics")


def physics_loop(steps: int):
    """The three steppers, coupled as the master couples the FMUs (Jacobi: each sees the others'
    outputs of the step before), on dlc_80's road at its speed."""
    from nms_models import parameters
    from nms_models.driver import DriverStepper, driver_from_parameters
    from nms_models.steering import SteeringStepper, steering_from_parameters
    from nms_models.vehicle import BicycleVehicle, VehicleStepper
    driver = DriverStepper(driver_from_parameters({}), STEP)
    steering = SteeringStepper(steering_from_parameters(parameters.values(parameters.STEERING)), STEP)
    vehicle = VehicleStepper(BicycleVehicle.from_parameters({**parameters.values(parameters.VEHICLE), "tyre_model": "linear"}), STEP)
    sw = sw_rate = Fy_front = T_hand = delta = 0.0
    vy, r, X, Y, psi = vehicle.x
    for k in range(steps):
        T_next = driver.step(k * STEP, sw, sw_rate, X, Y, psi, vy, r, 0.0)["T_hand"]
        sw, sw_rate, delta_next, *_ = steering.step(T_hand, Fy_front, 0.0)
        Fy_front = vehicle.step(delta, 0.0)[0]
        vy, r, X, Y, psi = vehicle.x
        T_hand, delta = T_next, delta_next


def child(config: str, steps: int, fmu_dir: Path):
    """One configuration for `steps` steps (run under valgrind by the parent)."""
    if config == "physics":
        physics_loop(steps)
        return
    sys.path.insert(0, str(HERE))
    import bench_cosim
    with tempfile.TemporaryDirectory(prefix="bench_instructions_") as tmp:
        bench = bench_cosim.Bench(fmu_dir, Path(tmp))
        duration = steps * STEP
        if config == "ours":
            bench.ours(duration)
        else:
            bench.floor("plain" if config == "floor" else "thin", duration)


def counted(config: str, steps: int, fmu_dir: Path) -> int:
    """Instructions of the whole child process under callgrind."""
    env = {**os.environ, "PYTHONHASHSEED": "0", "OPENBLAS_NUM_THREADS": "1"}
    cmd = ["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null", sys.executable, __file__,
           "--child", config, "--steps", str(steps), "--fmus", str(fmu_dir)]
    done = subprocess.run(cmd, env=env, cwd=ROOT, capture_output=True, text=True)
    found = re.search(r"Collected : (\d+)", done.stderr)
    if done.returncode != 0 or not found:
        tail = "\n".join(done.stderr.strip().splitlines()[-5:])
        raise SystemExit(f"bench_instructions: {config} with {steps} steps failed under valgrind:\n{tail}")
    return int(found.group(1))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fmus", default=str(ROOT / "build" / "fmus"), help="our built FMUs (default build/fmus)")
    parser.add_argument("--steps", type=int, default=1000, help="macro steps counted (default 1000)")
    parser.add_argument("--only", choices=CONFIGS, action="append",
                        help="count only this configuration (repeatable; ratios need all four)")
    parser.add_argument("--json", metavar="FILE", help="write the counts as JSON to FILE")
    parser.add_argument("--child", choices=CONFIGS, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    fmu_dir = Path(args.fmus).resolve()
    if args.child:
        child(args.child, args.steps, fmu_dir)
        return
    if shutil.which("valgrind") is None:
        raise SystemExit("bench_instructions: valgrind not found: install it (apt install valgrind) "
                         "or use bench_cosim.py's wall times")
    sys.path.insert(0, str(HERE))
    import bench_cosim
    source_hash = bench_cosim.check_build(fmu_dir)
    # Each FMU file is extracted once per content, by the first process that loads it (master/slave.py):
    # a fresh build's extraction must not land in only one of a configuration's two counted runs.
    subprocess.run([sys.executable, __file__, "--child", "ours", "--steps", "1", "--fmus", str(fmu_dir)],
                   cwd=ROOT, check=True)
    per_step = {}
    print(f"dlc_80 at {STEP * 1e3:g} ms, {args.steps} steps counted; FMUs {fmu_dir} (source hash {source_hash})")
    for config in args.only or CONFIGS:
        base, run = counted(config, WARM_UP, fmu_dir), counted(config, WARM_UP + args.steps, fmu_dir)
        per_step[config] = (run - base) / args.steps
        print(f"  {config:8s} {per_step[config] / 1e3:8.1f} k instructions per macro step", flush=True)
    ratios = {}
    if len(per_step) == len(CONFIGS):
        ours, floor, thin, physics = (per_step[c] for c in CONFIGS)
        ratios = {"ours / floor": ours / floor, "ours / floor'": ours / thin,
                  "(ours - floor) / floor": (ours - floor) / floor, "physics / (ours - floor)": physics / (ours - floor)}
        for name, value in ratios.items():
            print(f"  {name:26s} {value:6.3f}")
        print(f"  wrapper glue (ours - floor - physics): {(ours - floor - physics) / 1e3:.1f} k per macro step")
    if args.json:
        info = bench_cosim.machine(source_hash)
        Path(args.json).write_text(json.dumps({"steps": args.steps, "instructions_per_macro_step": per_step,
                                               "ratios": ratios, "machine": info}, indent=1) + "\n")
        print(f"JSON: {args.json}")


if __name__ == "__main__":
    main()
