"""One scenario end to end: the FMU system from the wiring, its execution, and in the output
folder results.csv, summary.json (status, metrics, the parameter values used, the overrides,
the numerics and the FMU build) and, optionally, plots."""
from __future__ import annotations

import warnings
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ... import interrupt, resources
from ...master import (CsvRecorder, FixedStepAlgorithm, Instance, Manipulator, StopRun, SystemStructure, TimeSeries,
                       UserError)
from ...runner.outputs import OutputFolder, write_json
from ...runner.stopping import interruptible
from ...master.model_description import ModelDescription, file_digest
from ..results import metrics
from . import wiring
from ..results.plots import FEEL_FILES    # the names only: matplotlib loads on the first plot
from ..scenarios.scenario import Scenario, check_size, estimate
from ..vehicles.mapping import BELIEFS, VehicleSwap, load_vehicle_swap
from .watch import ControllabilityWatch

DEFAULT_FMU_DIR = resources.default_fmu_dir()     # where `cosim build` writes (cosim/resources.py)
PREALLOCATED_ROWS = 1_000_000     # the recorded series beyond this (--allow-large) grows by doubling


def build_system(sc: Scenario, fmu_dir: Path, vehicle: SwappedVehicle | None = None):
    """(SystemStructure with start values, manipulators) of a scenario, optionally with a
    swapped-in vehicle: its instance, and the driver's beliefs about it (im_*) where the
    scenario does not set them."""
    plant = dict(sc.parameters.values, vehicle={}) if vehicle else sc.parameters.values
    values = wiring.start_values(plant, sc.parameters.internal_model_copy, sc.experiment.road)
    instances = {name: Instance(name, wiring.fmu_path(fmu_dir, name), values[name], {}, str(sc.file))
                 for name in wiring.INSTANCES}
    if vehicle is not None:
        for key, value in vehicle.beliefs.items():
            instances["driver"].start_values.setdefault(key, value)
        instances["vehicle"] = vehicle.swap.instance
    manipulators = [Manipulator(*route) for route in wiring.route_inputs(sc.experiment.inputs, values["steering"])]
    return SystemStructure(instances, wiring.CONNECTIONS), manipulators


@dataclass
class SwappedVehicle:
    """A --vehicle FMU ready to run: checked, identified, and what the driver believes of it."""
    swap: VehicleSwap
    beliefs: dict            # im_* the driver gets (empty: Table 2's, internal_model_copy "nominal")
    provenance: dict         # summary.json's "vehicle"


def swapped_vehicle(sc: Scenario, vehicle_file: str) -> SwappedVehicle:
    """Load a --vehicle file; the scenario's --set vehicle.* values go to its FMU (a scenario
    file's [vehicle] table is VehicleBicycle's and refused); check the mapping (units, axes) and
    probe the FMU (identify.py, cached); the driver's beliefs: [driver] of the file, else its
    [identified] values if they are for this FMU, mapping and parameters, else identified now."""
    from ..vehicles import identify    # only a swapped vehicle needs these two
    from ..vehicles.units import check_mapping
    swap = load_vehicle_swap(vehicle_file)
    slave = ModelDescription.read(swap.instance.fmu, swap.where, "vehicle.fmu")
    check_mapping(swap, slave)                     # first: is it a vehicle, mapped right
    for key, value in swap.instance.start_values.items():
        slave.check_value(key, value, swap.where, f"vehicle.parameters.{key}")
    for key in sorted(sc.parameters.values["vehicle"]):
        where = sc.parameters.origin[("vehicle", key)]
        if where != "--set":
            raise UserError(where, f"vehicle.{key}", f"sets {key} for VehicleBicycle, which --vehicle {swap.where} "
                            "replaces", f"set your FMU's parameters in [vehicle.parameters] of {swap.where} or with "
                            "--set vehicle.NAME=VALUE (and driver.im_* for the driver's belief), or drop [vehicle]")
        value = sc.parameters.values["vehicle"][key]
        if isinstance(value, float) and value.is_integer() and slave.variables.get(key) is not None \
                and slave.variables[key].type in ("Integer", "Enumeration"):
            value = int(value)
        try:
            slave.check_value(key, value, "--set", f"vehicle.{key}")
        except UserError as err:                   # say which FMU: the one of the --vehicle file
            raise UserError(err.where, err.field, f"{err.problem} (the FMU of --vehicle {swap.where})", err.fix) from None
        swap.instance.start_values[key] = value
    sha = file_digest(swap.instance.fmu)
    key = swap.key(sha)
    identified = swap.identified if swap.identified and swap.identified.get("key") == key else None
    if identified is not None:
        identified = {**identified, "source": f"[identified] of {swap.where}"}
    else:
        identified = identify.equivalent_bicycle(swap, sha)
    beliefs, source = {}, "Table 2 (internal_model_copy = \"nominal\")"
    if sc.parameters.internal_model_copy == "adapted":
        beliefs = {**identified["driver"], **swap.beliefs}
        source = identified["source"] if not swap.beliefs else f"[driver] of {swap.where}, the rest {identified['source']}"
        poor = {k: v for k, v in identified.get("vaf", {}).items() if v < identify.MIN_VAF}
        if poor and set(swap.beliefs) != set(BELIEFS):
            raise UserError(swap.where, "identified", f"the equivalent bicycle accounts for only "
                            f"{', '.join(f'{v:.1%} of {k}' for k, v in poor.items())} ({identified.get('vaf_band')})",
                            f"give the driver's beliefs in [driver] ({', '.join(BELIEFS)}) of {swap.where}, or use "
                            "internal_model_copy = \"nominal\"")
    provenance = {**swap.describe(sha, slave), "identified": {k: identified.get(k) for k in
                  ("source", "speed", "parameters", "input_hold", "vaf", "vaf_band", "checks")},
                  "driver_beliefs": source}
    return SwappedVehicle(swap, beliefs, provenance)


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
    refused naming the file or the --set that set it and the field as written there, and every
    input target. A swapped vehicle's values and ports are checked by swapped_vehicle; execution
    checks the rest (the connections, our im_* copies)."""
    slaves = {name: ModelDescription.read(inst.fmu, inst.where, f"{name}.fmu") for name, inst in system.instances.items()}
    for (inst, key), where in sc.parameters.origin.items():
        if not (swapped and inst == "vehicle"):
            slaves[inst].check_value(key, sc.parameters.values[inst][key], where, f"{inst}.{key}")
    for i, spec in enumerate(sc.experiment.inputs):
        if spec["target"] != "front_axle_force":
            inst, _, port = spec["target"].partition(".")
            slaves[inst].variable(system.instances[inst].port(port).variable, ("input",), str(sc.file),
                                  f"input[{i}].target")


def prepare(sc: Scenario, fmu_dir: Path = DEFAULT_FMU_DIR, vehicle_file=None, observers=(), vehicle=None):
    """(Execution, road, cones) ready to run, every port and start value checked; vehicle: a
    SwappedVehicle already set up (else one from vehicle_file, if given)."""
    if vehicle is None and vehicle_file:
        vehicle = swapped_vehicle(sc, vehicle_file)
    check_built(Path(fmu_dir), [i for i in wiring.INSTANCES if not (vehicle and i == "vehicle")])
    system, manipulators = build_system(sc, Path(fmu_dir), vehicle)
    check_values(sc, system, swapped=vehicle is not None)
    road, cones, follows_road = wiring.road_of(system.instances["driver"].start_values)
    watch = ControllabilityWatch(road if follows_road else None)
    execution = interruptible(system, FixedStepAlgorithm(sc.numerics.step), sc.numerics.output_interval,
                              manipulators, [*observers, watch])
    return execution, road, cones


# What a run writes into its output folder; an earlier run's files of these names that the new
# run does not write again are stale and removed (runner/outputs.py).
RUN_FILES = ("results.csv", "summary.json", "path.png", "steering_angle.png", "torques.png",
             "steering_feel.png", "lateral_acceleration.png", *FEEL_FILES.values())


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
    try:
        vehicle = swapped_vehicle(sc, vehicle_file) if vehicle_file else None
    except StopRun as err:                  # the swapped FMU broke while it was identified
        return {"scenario": sc.name, "status": err.status, "message": err.message, "t_end": 0.0, "metrics": {},
                "written": False}
    calibration = [calibrate(sc, i, fmu_dir, vehicle) for i, spec in enumerate(sc.experiment.inputs)
                   if "calibrate" in spec]
    execution, road, cones = prepare(sc, fmu_dir, observers=[series], vehicle=vehicle)
    parameters = execution.parameter_values()
    summary = {"scenario": sc.name, "status": "running", "thesis": sc.experiment.thesis,
               "step": sc.numerics.step, "duration": sc.experiment.duration, "metrics": {},
               **sc.describe(), "size_estimate": estimate(sc), "parameters": parameters,
               "internal_model": {k: v for k, v in parameters["driver"].items() if k.startswith("im_")},
               "fmus": {name: {"file": str(inst.fmu), "sha256": file_digest(inst.fmu)}
                        for name, inst in execution.system.instances.items()}}
    if vehicle is not None:
        summary["vehicle"] = vehicle.provenance
    if calibration:
        summary["calibration"] = calibration
    if out is None:
        return _execute(sc, execution, series, road, cones, summary, None, False, extra_metrics)
    with OutputFolder(out, "--out", owned=RUN_FILES) as folder:
        execution.observers.insert(0, CsvRecorder(folder.staged("results.csv")))
        write_summary(folder.staging, summary)
        return _execute(sc, execution, series, road, cones, summary, folder, plots, extra_metrics)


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
    if result.status == "interrupted":
        raise interrupt.Interrupted(interrupt.STATE.pending or 2)
    if result.status != "ok":
        raise UserError(str(sc.file), "target_ay", f"the run that finds the input amplitude ended {result.status}: "
                        f"{result.message}", "lower target_ay or check the scenario")
    return series.table()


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
                                                     sc.experiment.amplitude_window, cones=cones,
                                                     driver_values=summary["parameters"]["driver"])
                if extra_metrics is not None and result.status == "ok":
                    summary["metrics"].update(extra_metrics(summary))
                if sc.experiment.analysis and result.status == "ok":
                    from ..feel import iso_tests    # ISO steering-feel scenarios only
                    try:
                        summary["metrics"].update(iso_tests.metrics(sc, data, summary["parameters"]))
                    except ValueError as err:       # e.g. too few settled cycles: the run stands, the analysis not
                        summary["analysis_error"] = str(err)
            if caught:
                summary["warnings"] = sorted({f"{w.category.__name__}: {w.message}" for w in caught})[:20]
            if folder is not None and len(data["time"]):
                if plots:
                    from ..results.plots import plot_run
                    plot_run(data, road, cones, sc.name, folder.staging, summary["parameters"]["driver"])
                    if sc.experiment.analysis and "analysis_error" not in summary and result.status == "ok":
                        from ..results.plots import plot_feel
                        plot_feel(data, sc.experiment.analysis, summary["metrics"], sc.name, folder.staging,
                                  sc.experiment.amplitude_window)
                write_summary(folder.staging, summary)
                folder.commit()
    summary["written"] = folder is not None and folder.committed
    return summary


def write_summary(out: Path, summary: dict):
    write_json(Path(out) / "summary.json", summary, indent=2)
