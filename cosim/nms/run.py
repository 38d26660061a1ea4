"""One scenario end to end: the FMU system from the wiring, its execution, and in the output
folder results.csv, summary.json (status, metrics, the parameter values used, the overrides,
the numerics and the FMU build) and, optionally, plots."""
from __future__ import annotations

import hashlib
import warnings
import zipfile
from pathlib import Path

from .. import interrupt, resources
from ..master import (CsvRecorder, Execution, FixedStepAlgorithm, Instance, Manipulator, Slave, SystemStructure,
                      TimeSeries, UserError)
from ..master.outputs import OutputFolder, write_json
from . import metrics, wiring
from .scenario import Scenario, check_size, estimate
from .vehicle_swap import load_vehicle_swap
from .watch import ControllabilityWatch

DEFAULT_FMU_DIR = resources.default_fmu_dir()     # where `cosim build` writes (cosim/resources.py)
PREALLOCATED_ROWS = 1_000_000     # the recorded series beyond this (--allow-large) grows by doubling


def build_system(sc: Scenario, fmu_dir: Path, vehicle: Instance | None = None):
    """(SystemStructure with start values, manipulators) of a scenario, optionally with a
    swapped-in vehicle instance."""
    values = wiring.start_values(sc.parameters.values, sc.parameters.internal_model_copy, sc.experiment.road)
    instances = {name: Instance(name, wiring.fmu_path(fmu_dir, name), values[name], {}, str(sc.file))
                 for name in wiring.INSTANCES}
    if vehicle is not None:
        if sc.parameters.values["vehicle"]:
            first = sorted(sc.parameters.values["vehicle"])[0]
            raise UserError(sc.parameters.origin[("vehicle", first)], f"vehicle.{first}",
                            f"sets {', '.join(sorted(sc.parameters.values['vehicle']))} "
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


def check_values(sc: Scenario, system: SystemStructure, swapped: bool = False):
    """Every value the user set, against the FMU's model description (name, causality, type),
    refused naming the file or the --set that set it and the field as written there; a swapped
    vehicle's ports (every canonical port, its own variable) and values; every input target.
    Execution checks the rest (the connections, our im_* copies)."""
    slaves = {name: Slave(name, inst.fmu, inst.where) for name, inst in system.instances.items()}
    for (inst, key), where in sc.parameters.origin.items():
        slaves[inst].check_value(key, sc.parameters.values[inst][key], where, f"{inst}.{key}")
    if swapped:                                   # the --vehicle file: its ports, then its values
        vehicle = system.instances["vehicle"]
        used = {}
        for canon, causality in [(p, "input") for p in wiring.VEHICLE_INPUTS] + \
                [(p, "output") for p in wiring.VEHICLE_OUTPUTS]:
            variable = vehicle.port(canon).variable
            slaves["vehicle"].variable(variable, (causality,), vehicle.where, f"vehicle.ports.{canon}")
            if variable in used:
                raise UserError(vehicle.where, f"vehicle.ports.{canon}", f"maps to '{variable}', which "
                                f"vehicle.ports.{used[variable]} maps to as well",
                                "give each port its own FMU variable (a port left out maps to the variable of its name)")
            used[variable] = canon
        for key, value in vehicle.start_values.items():
            slaves["vehicle"].check_value(key, value, vehicle.where, f"vehicle.parameters.{key}")
    for i, spec in enumerate(sc.experiment.inputs):
        if spec["target"] != "front_axle_force":
            inst, _, port = spec["target"].partition(".")
            slaves[inst].variable(system.instances[inst].port(port).variable, ("input",), str(sc.file),
                                  f"input[{i}].target")


def prepare(sc: Scenario, fmu_dir: Path = DEFAULT_FMU_DIR, vehicle_file=None, observers=()):
    """(Execution, road, cones) ready to run, every port and start value checked."""
    vehicle = load_vehicle_swap(vehicle_file) if vehicle_file else None
    check_built(Path(fmu_dir), [i for i in wiring.INSTANCES if not (vehicle and i == "vehicle")])
    system, manipulators = build_system(sc, Path(fmu_dir), vehicle)
    check_values(sc, system, swapped=vehicle is not None)
    road, cones, follows_road = wiring.road_of(system.instances["driver"].start_values)
    watch = ControllabilityWatch(road if follows_road else None)
    execution = Execution(system, FixedStepAlgorithm(sc.numerics.step), sc.numerics.output_interval,
                          manipulators, [*observers, watch])
    return execution, road, cones


# What a run writes into its output folder; an earlier run's files of these names that the new
# run does not write again are stale and removed (master/outputs.py).
RUN_FILES = ("results.csv", "summary.json", "path.png", "steering_angle.png", "torques.png",
             "steering_feel.png", "lateral_acceleration.png")


def run(sc: Scenario, out: Path | None = None, fmu_dir: Path = DEFAULT_FMU_DIR, vehicle_file=None,
        plots=True, extra_metrics=None) -> dict:
    """Run a scenario; with `out`, write results.csv, summary.json and the plots there.

    Everything is checked before the output folder is touched. The files are written into the
    folder's staging area and replace the earlier run's only when the run has at least one
    sample to show (complete, or marked "partial" with its status: failed, uncontrollable,
    interrupted); a run that fails before its first sample leaves the folder as it was.
    extra_metrics(summary) -> dict: metrics added to a run that is ok (the normalised costs).
    """
    check_size(sc)
    series = TimeSeries(rows=min(estimate(sc)["rows"], PREALLOCATED_ROWS))
    execution, road, cones = prepare(sc, fmu_dir, vehicle_file, [series])
    summary = {"scenario": sc.name, "status": "running", "thesis": sc.experiment.thesis,
               "step": sc.numerics.step, "duration": sc.experiment.duration, "metrics": {},
               **sc.describe(), "size_estimate": estimate(sc), "parameters": execution.parameter_values(),
               "fmus": {name: {"file": str(inst.fmu), "sha256": file_digest(inst.fmu)}
                        for name, inst in execution.system.instances.items()}}
    if out is None:
        return _execute(sc, execution, series, road, cones, summary, None, False, extra_metrics)
    with OutputFolder(out, "--out", owned=RUN_FILES) as folder:
        execution.observers.insert(0, CsvRecorder(folder.staged("results.csv")))
        write_summary(folder.staging, summary)
        return _execute(sc, execution, series, road, cones, summary, folder, plots, extra_metrics)


def _execute(sc, execution, series, road, cones, summary, folder, plots, extra_metrics):
    """The execution and what follows it. A signal during the metrics or plots is held back
    until the results are safe in the folder (interrupt.deferred)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")         # numpy's warnings inside the FMUs: into the summary
        result = execution.run(until=sc.experiment.duration)
        with interrupt.deferred():
            summary.update(status=result.status, message=result.message, t_end=result.t_end,
                           wall_seconds=round(result.wall_seconds, 3),
                           realtime_factor=round(result.t_end / result.wall_seconds, 2) if result.wall_seconds else None)
            if result.status != "ok":
                summary["partial"] = True
            data = series.table()
            if len(data["time"]):
                summary["metrics"] = metrics.compute(data, road, result.status, sc.costs.cocontraction_time_factor,
                                                     sc.experiment.amplitude_window)
                if extra_metrics is not None and result.status == "ok":
                    summary["metrics"].update(extra_metrics(summary))
            if caught:
                summary["warnings"] = sorted({f"{w.category.__name__}: {w.message}" for w in caught})[:20]
            if folder is not None and len(data["time"]):
                if plots:
                    from .plots import plot_run
                    plot_run(data, road, cones, sc.name, folder.staging)
                write_summary(folder.staging, summary)
                folder.commit()
    summary["written"] = folder is not None and folder.committed
    return summary


def write_summary(out: Path, summary: dict):
    write_json(Path(out) / "summary.json", summary, indent=2)
