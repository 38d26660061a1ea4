"""Run one scenario end to end: results.csv, summary.json and plots in an output folder."""
from __future__ import annotations

import json
from pathlib import Path

from nms_models.parameters import PREVIEW
from nms_models.road import make_road

from . import metrics
from .execution import Execution
from .observers import ControllabilityWatch, Recorder
from .plots import plot_run
from .scenario import Scenario, build_system, check_step, load_vehicle_swap

DEFAULT_FMU_DIR = Path(__file__).resolve().parent.parent / "build" / "fmus"


def scenario_road(sc: Scenario, driver_params: dict):
    width = float(driver_params.get("vehicle_width", PREVIEW["vehicle_width"].value))
    x0 = float(driver_params.get("road_x_start", PREVIEW["road_x_start"].value))
    return make_road(sc.road, width, x0)


def run(sc: Scenario, out: Path, step=None, fmu_dir: Path = DEFAULT_FMU_DIR, vehicle_file=None,
        plots=True, output_interval=None, normalise=True, cache_dir=None) -> dict:
    """Run sc into out. With normalise, a scenario that names a reference run also gets
    P, MW, PW and TOT (SPEC D9), the reference computed once and cached."""
    h = check_step(sc, step)
    vehicle = load_vehicle_swap(vehicle_file) if vehicle_file else None
    system, params, manipulators = build_system(sc, Path(fmu_dir), vehicle)
    road, cones = scenario_road(sc, params["driver"])
    execution = Execution(system, h, sc.duration, manipulators, output_interval or sc.output_interval)
    execution.check_start_values(params)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    columns, _ = execution.recorded_columns()
    summary = {"scenario": sc.name, "status": "running", "thesis": sc.thesis, "step": h,
               "duration": sc.duration, "metrics": {}}
    _write_summary(out, summary)
    recorder = Recorder(out / "results.csv", columns)
    follows_road = params["driver"].get("desired_source", "preview") == "preview"
    watch = ControllabilityWatch(columns, road if follows_road else None)
    try:
        result = execution.run(params, observers=[watch], record=recorder.observe)
    finally:
        recorder.close()
    summary.update(status=result.status, message=result.message, t_end=result.t_end,
                   wall_seconds=round(result.wall_seconds, 3),
                   realtime_factor=round(result.t_end / result.wall_seconds, 2) if result.wall_seconds else None)
    if result.status != "ok":
        summary["partial"] = True
    data = recorder.table()
    if len(data["time"]):
        summary["metrics"] = metrics.compute(data, road, result.status, sc.cocontraction_time_factor,
                                             sc.amplitude_window)
        if plots:
            plot_run(data, road, cones, sc.name, out)
    if normalise and sc.reference and result.status == "ok" and vehicle_file is None:
        summary["metrics"].update(normalised_costs(summary["metrics"], sc.reference, h, fmu_dir, cache_dir))
    _write_summary(out, summary)
    return summary


def normalised_costs(m: dict, reference: str, step: float, fmu_dir: Path, cache_dir=None) -> dict:
    """P, MW, PW: the run's mean costs over those of the reference run; TOT = P + MW + PW."""
    from .batch import DEFAULT_CACHE, RunSpec, cached_run
    ref = cached_run(RunSpec(reference, (), step), Path(fmu_dir), cache_dir or DEFAULT_CACHE)
    if ref["status"] != "ok":
        return {}
    return {**metrics.normalised(m, ref["metrics"]), "reference_run": reference}


def _write_summary(out: Path, summary: dict):
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
