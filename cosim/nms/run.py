"""One scenario end to end: the FMU system from the wiring, its execution, and in the output
folder results.csv, summary.json (status, metrics, the parameter values used, the overrides,
the numerics and the FMU build) and, optionally, plots."""
from __future__ import annotations

import hashlib
import json
import zipfile
from pathlib import Path

from .. import resources
from ..master import (CsvRecorder, Execution, FixedStepAlgorithm, Instance, Manipulator, SystemStructure,
                      TimeSeries, UserError)
from . import metrics, wiring
from .scenario import Scenario
from .vehicle_swap import load_vehicle_swap
from .watch import ControllabilityWatch

DEFAULT_FMU_DIR = resources.default_fmu_dir()     # where `cosim build` writes (cosim/resources.py)


def build_system(sc: Scenario, fmu_dir: Path, vehicle: Instance | None = None):
    """(SystemStructure with start values, manipulators) of a scenario, optionally with a
    swapped-in vehicle instance."""
    values = wiring.start_values(sc.parameters.values, sc.parameters.internal_model_copy, sc.experiment.road)
    instances = {name: Instance(name, wiring.fmu_path(fmu_dir, name), values[name], {}, str(sc.file))
                 for name in wiring.INSTANCES}
    if vehicle is not None:
        if sc.parameters.values["vehicle"]:
            raise UserError(str(sc.file), "vehicle", f"sets {', '.join(sorted(sc.parameters.values['vehicle']))} "
                            f"for VehicleBicycle, which --vehicle {vehicle.where} replaces",
                            f"set your FMU's parameters in [vehicle.parameters] of {vehicle.where} "
                            "(and driver.im_* for the driver's belief), or drop [vehicle] / --set vehicle.*")
        instances["vehicle"] = vehicle
    manipulators = [Manipulator(*route) for route in wiring.route_inputs(sc.experiment.inputs, values["steering"])]
    return SystemStructure(instances, wiring.CONNECTIONS), manipulators


_DIGESTS: dict[tuple, str] = {}


def file_digest(path: Path) -> str:
    """sha256 of a file, computed once per process and version of the file."""
    st = Path(path).stat()
    key = (str(Path(path).resolve()), st.st_mtime_ns, st.st_size)
    if key not in _DIGESTS:
        _DIGESTS[key] = hashlib.sha256(Path(path).read_bytes()).hexdigest()
    return _DIGESTS[key]


def check_built(fmu_dir: Path, instances=wiring.INSTANCES):
    """One line naming the folder looked in and the fix when an FMU of ours is not built there,
    or was built from other sources than these (an edited model or an upgraded package: its
    results would silently be the old model's)."""
    default = Path(fmu_dir).resolve() == DEFAULT_FMU_DIR.resolve()
    fix = ("run 'cosim build', which builds into it" if default
           else f"run 'cosim build --out {fmu_dir}', or give --fmus the folder of the built FMUs")
    missing = [wiring.fmu_path(fmu_dir, i).name for i in instances if not wiring.fmu_path(fmu_dir, i).is_file()]
    if missing:
        raise UserError(str(fmu_dir), ", ".join(missing),
                        f"FMU not found in {'the default FMU folder (' + resources.fmu_dir_rule() + ')' if default else 'this folder'}",
                        fix)
    current = f"_nmsfmu_{resources.fmu_source_hash()}"
    for instance in instances:
        path = wiring.fmu_path(fmu_dir, instance)
        with zipfile.ZipFile(path) as z:
            bundles = {n.split("/")[1] for n in z.namelist() if n.startswith("resources/_nmsfmu_")}
        if bundles != {current}:
            raise UserError(str(path), "build", f"built from other model sources ({', '.join(sorted(bundles)) or 'none'}) "
                            f"than this nms-cosim ({current})", fix.replace("builds into it", "rebuilds it"))


def prepare(sc: Scenario, fmu_dir: Path = DEFAULT_FMU_DIR, vehicle_file=None, observers=()):
    """(Execution, road, cones) ready to run, every port and start value checked."""
    vehicle = load_vehicle_swap(vehicle_file) if vehicle_file else None
    check_built(Path(fmu_dir), [i for i in wiring.INSTANCES if not (vehicle and i == "vehicle")])
    system, manipulators = build_system(sc, Path(fmu_dir), vehicle)
    road, cones, follows_road = wiring.road_of(system.instances["driver"].start_values)
    watch = ControllabilityWatch(road if follows_road else None)
    execution = Execution(system, FixedStepAlgorithm(sc.numerics.step), sc.numerics.output_interval,
                          manipulators, [*observers, watch])
    for port in wiring.VEHICLE_INPUTS:
        execution.resolve("vehicle", port, ("input",))
    for port in wiring.VEHICLE_OUTPUTS:
        execution.resolve("vehicle", port, ("output",))
    return execution, road, cones


def run(sc: Scenario, out: Path, fmu_dir: Path = DEFAULT_FMU_DIR, vehicle_file=None, plots=True) -> dict:
    out = Path(out)
    series = TimeSeries()
    execution, road, cones = prepare(sc, fmu_dir, vehicle_file, [CsvRecorder(out / "results.csv"), series])
    out.mkdir(parents=True, exist_ok=True)
    summary = {"scenario": sc.name, "status": "running", "thesis": sc.experiment.thesis,
               "step": sc.numerics.step, "duration": sc.experiment.duration, "metrics": {},
               **sc.describe(), "parameters": execution.parameter_values(),
               "fmus": {name: {"file": str(inst.fmu), "sha256": file_digest(inst.fmu)}
                        for name, inst in execution.system.instances.items()}}
    write_summary(out, summary)
    result = execution.run(until=sc.experiment.duration)
    summary.update(status=result.status, message=result.message, t_end=result.t_end,
                   wall_seconds=round(result.wall_seconds, 3),
                   realtime_factor=round(result.t_end / result.wall_seconds, 2) if result.wall_seconds else None)
    if result.status != "ok":
        summary["partial"] = True
    data = series.table()
    if len(data["time"]):
        summary["metrics"] = metrics.compute(data, road, result.status, sc.costs.cocontraction_time_factor,
                                             sc.experiment.amplitude_window)
        if plots:
            from .plots import plot_run
            plot_run(data, road, cones, sc.name, out)
    write_summary(out, summary)
    return summary


def write_summary(out: Path, summary: dict):
    (Path(out) / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
