"""An input's amplitude found for a target lateral acceleration before the run (the ISO
steering-feel tests: 0.2 g peak in the weave, 4 m/s2 steady in the step steer)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ... import interrupt
from ...master import StopRun, TimeSeries, UserError
from ...runner.summary import Status
from ..scenarios import Scenario, estimate
from .build import prepare

PREALLOCATED_ROWS = 1_000_000     # the recorded series beyond this (--allow-large) grows by doubling


CALIBRATION_TOLERANCE = 0.005    # relative: the lateral acceleration an input's amplitude is found for
CALIBRATION_RUNS = 5


def calibrate(sc: Scenario, index: int, fmu_dir: Path, vehicle=None) -> dict:
    """The amplitude of input `index` that gives its target_ay (ISO tests: 0.2 g peak in the
    weave, 4 m/s2 steady in the step steer): runs in memory, each scaling the amplitude by
    target / measured (exact for a linear car; a non-linear one takes a few more), until the
    measured ay is within 0.5 % of the target. The input's amplitude is set to it; the record
    of the runs goes into summary.json's "calibration"."""
    spec = sc.experiment.inputs[index]
    target, measure = spec["calibrate"]["ay"], spec["calibrate"]["measure"]
    runs = []
    while True:
        amplitude = spec["fields"]["amplitude"]
        measured = measured_ay(_run_in_memory(sc, fmu_dir, vehicle), measure, sc.experiment.amplitude_window)
        runs.append({"amplitude": amplitude, "ay": measured})
        if abs(measured / target - 1.0) <= CALIBRATION_TOLERANCE:
            break
        if not measured > 0 or len(runs) == CALIBRATION_RUNS:
            raise UserError(str(sc.file), f"input[{index}].target_ay", f"no amplitude found for {target:g} m/s2 "
                            f"of {measure} ay in {len(runs)} runs (last: amplitude {amplitude:.6g}, ay {measured:.6g})",
                            "give a target the car can reach (its linear range), or an amplitude without target_ay")
        spec["fields"]["amplitude"] = amplitude * target / measured
    return {"input": index, "target_ay": target, "measure": measure, "amplitude": spec["fields"]["amplitude"],
            "runs": runs}


def measured_ay(data: dict, measure: str, window: float | None) -> float:
    """|ay| as an ISO test states it: the peak over the analysis window (the settled cycles), or
    the steady value (mean over the last second)."""
    t, ay = data["time"], data["vehicle.ay"]
    if measure == "peak":
        return float(np.max(np.abs(ay[t >= t[-1] - window] if window else ay)))
    return float(abs(np.mean(ay[t >= t[-1] - 1.0])))


def _run_in_memory(sc: Scenario, fmu_dir: Path, vehicle) -> dict:
    series = TimeSeries(rows=min(estimate(sc)["rows"], PREALLOCATED_ROWS))
    execution, _, _ = prepare(sc, fmu_dir, observers=[series], vehicle=vehicle)
    result = execution.run(until=sc.experiment.duration)
    if result.status == Status.INTERRUPTED:
        raise interrupt.Interrupted(interrupt.STATE.pending or 2)
    if result.status != Status.OK and interrupt.STATE.pending == interrupt.TIMEOUT:
        raise StopRun(Status.FAILED, f"{sc.file}: the run that finds the input amplitude: {result.message}")
    if result.status != Status.OK:
        raise UserError(str(sc.file), "target_ay", f"the run that finds the input amplitude ended {result.status}: "
                        f"{result.message}", "lower target_ay or check the scenario")
    return series.table()
