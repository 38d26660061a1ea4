#!/usr/bin/env python
"""Work-precision of the master: the coupling error against CPU time, fixed steps against the
error-controlled adaptive master, on dlc_80 and lane_keeping_relaxed.

    python benchmarks/work_precision.py [--fmus DIR] [--out DIR] [--scenarios dlc_80 ...]

The error of a run is the maximum absolute difference of vehicle.Y and driver.T_hand from a
0.25 ms run of the same scenario, at the 10 ms output points (the 0.25 ms run's own error is
about 1/16 of the 1 ms run's). CPU time is the process time of the execution (set-up included,
one run each, in this process: the FMUs' first discretisation counts once per run). Writes
work_precision.json and work_precision.png (error against CPU time, and against macro steps)
into --out (default benchmarks/out, not committed).

libcosim's ECCO (benchmarks/ecco_run.py, through libcosimpy, if installed) runs the SSP of
`cosim export` of each scenario that can be exported, at ECCO_TOLERANCES (absolute, on the
energy residual of a step on the hand bond, J); its steps end off the output points, so its
series is interpolated linearly onto them (CPU time: the simulation loop in its own process).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
FIXED_STEPS = (0.5e-3, 1e-3, 2e-3, 4e-3)
TOLERANCES = (1e-3, 3e-3, 1e-2)
TRUTH_STEP = 0.25e-3
ECCO_TOLERANCES = (1e-7, 1e-6)
COLUMNS = ("vehicle.Y", "driver.T_hand")


def one_run(name, fmu_dir, step=1e-3, tolerance=None):
    """(recorded table, macro steps, CPU seconds, the adaptive master's description or None)."""
    from cosim.master import TimeSeries
    from cosim.nms import scenarios
    from cosim.nms.system.build import prepare
    sc = scenarios.Scenario.load(name, [], step=step)
    series = TimeSeries()
    start = time.process_time()
    execution, _, _ = prepare(sc, fmu_dir, observers=[series], tolerance=tolerance)
    result = execution.run(until=sc.experiment.duration)
    cpu = time.process_time() - start
    if result.status != "ok":
        raise SystemExit(f"work_precision: {name} at {step} / {tolerance}: {result.status}: {result.message}")
    describe = execution.algorithm.describe() if tolerance is not None else None
    return series.table(), result.steps, cpu, describe


def errors(table, truth):
    import numpy as np
    t = np.round(np.asarray(table["time"]), 9)
    tt = np.round(np.asarray(truth["time"]), 9)
    pick = np.isin(tt, t)
    keep = np.isin(t, tt)
    return {c: float(np.max(np.abs(np.asarray(table[c])[keep] - np.asarray(truth[c])[pick]))) for c in COLUMNS}


def measure(name, fmu_dir) -> dict:
    truth = one_run(name, fmu_dir, TRUTH_STEP)[0]
    rows = []
    for step in FIXED_STEPS:
        table, steps, cpu, _ = one_run(name, fmu_dir, step)
        rows.append({"run": f"fixed {step * 1e3:g} ms", "macro_steps": steps, "cpu_s": round(cpu, 3), **errors(table, truth)})
        print(name, rows[-1], flush=True)
    for tol in TOLERANCES:
        table, steps, cpu, describe = one_run(name, fmu_dir, tolerance=tol)
        rows.append({"run": f"adaptive {tol:g}", "macro_steps": steps, "cpu_s": round(cpu, 3), **errors(table, truth),
                     "rejected": describe["rejected"], "state_save_restore_s": describe["state_save_restore_seconds"]})
        print(name, rows[-1], flush=True)
    rows += ecco_rows(name, fmu_dir, truth)
    return {"truth": f"fixed {TRUTH_STEP * 1e3:g} ms", "rows": rows}


def ecco_rows(name, fmu_dir, truth) -> list:
    """libcosim's ECCO on the exported SSP, or [] (and why, on stdout) where it cannot run."""
    import importlib.util
    import subprocess
    import tempfile
    import numpy as np
    from cosim import cli
    from cosim.master import UserError
    if importlib.util.find_spec("libcosimpy") is None:
        print(f"{name}: ECCO not run: libcosimpy is not installed (pip install libcosimpy)")
        return []
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        ssp = Path(tmp) / f"{name}.ssp"
        try:
            code = cli.main(["export", name, "--ssp", str(ssp), "--fmus", str(fmu_dir)])
        except (UserError, SystemExit):
            code = 2
        if code != 0:
            print(f"{name}: ECCO not run: the scenario cannot be exported to SSP")
            return []
        from cosim.nms import scenarios
        duration = scenarios.Scenario.load(name, []).experiment.duration
        for tol in ECCO_TOLERANCES:
            proc = subprocess.run([sys.executable, str(HERE / "ecco_run.py"), str(ssp), str(duration), str(tol)],
                                  capture_output=True, text=True, cwd=tmp)
            if proc.returncode != 0:
                print(f"{name}: ECCO {tol:g} failed: {proc.stderr.strip().splitlines()[-1:]}")
                continue
            run = json.loads(proc.stdout.strip().splitlines()[-1])
            t = np.asarray(truth["time"])             # both start from the same initial state at t = 0
            errs = {c: float(np.max(np.abs(np.interp(t, [0.0] + run["time"], [truth[c][0]] + run[c]) - np.asarray(truth[c]))))
                    for c in COLUMNS}
            rows.append({"run": f"ECCO {tol:g} J", "macro_steps": run["macro_steps"], "cpu_s": round(run["cpu_s"], 3), **errs})
            print(name, rows[-1], flush=True)
    return rows


def plot(results: dict, path: Path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(len(results), 2, figsize=(10, 4 * len(results)), squeeze=False)
    for (name, res), (ax_cpu, ax_steps) in zip(results.items(), axes):
        for kind, marker in (("fixed", "o-"), ("adaptive", "s--"), ("ECCO", "^:")):
            rows = [r for r in res["rows"] if r["run"].startswith(kind)]
            if not rows:
                continue
            for ax, x in ((ax_cpu, "cpu_s"), (ax_steps, "macro_steps")):
                ax.loglog([r[x] for r in rows], [r["vehicle.Y"] * 1e3 for r in rows], marker, label=kind)
                for r in rows:
                    ax.annotate(r["run"].split(" ", 1)[1], (r[x], r["vehicle.Y"] * 1e3), fontsize=7)
        ax_cpu.set(xlabel="CPU time [s]", ylabel="max |Y - Y_0.25ms| [mm]", title=f"{name}: error vs CPU time")
        ax_steps.set(xlabel="macro steps", ylabel="max |Y - Y_0.25ms| [mm]", title=f"{name}: error vs macro steps")
        for ax in (ax_cpu, ax_steps):
            ax.grid(True, which="both", alpha=0.3)
            ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fmus", default=str(ROOT / "build" / "fmus"), help="our built FMUs (default build/fmus)")
    parser.add_argument("--out", default=str(HERE / "out"), help="folder of the JSON and the plot")
    parser.add_argument("--scenarios", nargs="+", default=["dlc_80", "lane_keeping_relaxed"])
    args = parser.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    results = {name: measure(name, Path(args.fmus)) for name in args.scenarios}
    (out / "work_precision.json").write_text(json.dumps(results, indent=1))
    plot(results, out / "work_precision.png")
    print(f"-> {out / 'work_precision.json'}, {out / 'work_precision.png'}")


if __name__ == "__main__":
    main()
