"""One scenario end to end: the FMU system from the wiring, its execution, and in the output
folder results.csv, summary.json (status, metrics, the parameter values used, the overrides,
the numerics and the FMU build) and, optionally, plots."""
from __future__ import annotations

import warnings
from pathlib import Path

from ...master import StopRun, TimeSeries
from ...master.model_description import ModelDescription, file_digest
from ...runner import flow
from ...runner.outputs import OutputFolder, write_json
from ...runner.stopping import progress_line
from ...runner.summary import RunSummary, Status
from ..results import metrics
from ..results.plots import PLOT_FILES    # the names only: matplotlib loads on the first plot
from ..scenarios import Scenario, check_size, estimate
from ..vehicles.swapped import speed_in_run, swapped_vehicle
from . import coupling
from .build import DEFAULT_FMU_DIR, prepare
from .calibrate import PREALLOCATED_ROWS, calibrate
from .wiring import fmu_path, follows_road


# What a run writes into its output folder; an earlier run's files of these names that the new
# run does not write again are stale and removed (runner/outputs.py).
UNITS_FILE = "results.units.json"        # results.csv column -> unit (docs/results.md)
RUN_FILES = ("results.csv", UNITS_FILE, "summary.json", *PLOT_FILES)


def run(sc: Scenario, out: Path | None = None, fmu_dir: Path = DEFAULT_FMU_DIR, vehicle_file=None,
        plots=True, extra_metrics=None, identify_cache: Path | None = None, progress: bool = False,
        error_estimate: bool = False, tolerance: float | None = None) -> RunSummary:
    """Run a scenario; with `out`, write results.csv, summary.json and the plots there.

    Everything is checked before the output folder is touched. The files are written into the
    folder's staging area and replace the earlier run's only when the run has at least one
    sample to show (complete, or marked "partial" with its status: failed, uncontrollable,
    interrupted); a run that fails before its first sample leaves the folder as it was
    (cosim/runner/flow.py). extra_metrics(summary) -> dict: metrics added to a run that is ok
    (the normalised costs). identify_cache: the folder of a swapped vehicle's identification
    cache (default: identified/ in the default run cache). progress: a progress line on stderr
    if it is a terminal, while a swapped vehicle is identified and for a run that takes more than
    a few seconds (cosim run). error_estimate: summary.json gets coupling_error from two companion
    runs (coupling.py); tolerance: the error-controlled master.
    """
    check_size(sc)
    series = TimeSeries(rows=min(estimate(sc)["rows"], PREALLOCATED_ROWS))
    try:
        vehicle = swapped_vehicle(sc, vehicle_file, identify_cache, progress) if vehicle_file else None
    except StopRun as err:                  # the swapped FMU broke while it was identified
        return RunSummary.begin({"scenario": sc.name, "status": err.status, "message": err.message, "t_end": 0.0,
                                 "metrics": {}})
    calibration = [calibrate(sc, i, fmu_dir, vehicle) for i, spec in enumerate(sc.experiment.inputs)
                   if "calibrate" in spec]
    execution, road, cones = prepare(sc, fmu_dir, observers=[series], vehicle=vehicle, tolerance=tolerance)
    parameters = execution.parameter_values()
    head = {"scenario": sc.name, "status": Status.RUNNING, "thesis": sc.experiment.thesis,
            "step": sc.numerics.step, "duration": sc.experiment.duration, "metrics": {},
            **sc.describe(), "size_estimate": estimate(sc), "parameters": parameters,
            "internal_model": {k: v for k, v in parameters["driver"].items() if k.startswith("im_")},
            "fmus": {name: {"file": str(inst.fmu), "sha256": file_digest(inst.fmu)}
                     for name, inst in execution.system.instances.items()}}
    if vehicle is not None:
        head["vehicle"] = vehicle.provenance
    if calibration:
        head["calibration"] = calibration
    folder = OutputFolder(out, "--out", owned=RUN_FILES) if out is not None else None
    analysis = ScenarioAnalysis(sc, series, road, cones, plots and folder is not None, extra_metrics,
                                vehicle.provenance if vehicle is not None else None)
    analysis.units = column_units(execution, fmu_dir)
    analysis.coupling = coupling.CouplingCheck(sc, execution, fmu_dir, vehicle, error_estimate)
    if not progress:
        return flow.execute(execution, sc.experiment.duration, RunSummary.begin(head), folder, analysis)
    with progress_line(execution, sc.experiment.duration, sc.name):
        return flow.execute(execution, sc.experiment.duration, RunSummary.begin(head), folder, analysis)


class VehicleWarning(UserWarning):
    """What a swapped vehicle's run says of itself: another speed than the scenario's."""


class ScenarioAnalysis:
    """The scenario's part of the run flow (cosim/runner/flow.Analysis), for a run with at least
    one sample: the metrics on the recorded series (the normalised costs of extra_metrics and
    the ISO analysis of a run that is ok), then the plots."""

    def __init__(self, sc: Scenario, series: TimeSeries, road, cones, plots: bool, extra_metrics=None,
                 vehicle: dict | None = None):
        self.sc, self.series, self.road, self.cones = sc, series, road, cones
        self.plots, self.extra_metrics = plots, extra_metrics
        self.vehicle = vehicle          # a swapped vehicle's provenance (its speed, its warnings)
        self.data = None
        self.units = {}           # results.csv column -> unit (column_units)
        self.coupling = None

    def metrics(self, summary: RunSummary, result):
        sc, data = self.sc, self.series.table()
        self.data = data
        if not len(data["time"]):
            return
        ok = summary.status is Status.OK
        driver = summary.record["parameters"]["driver"]
        if self.vehicle is not None:
            slowed = speed_in_run(data, self.vehicle["speed"])
            self.vehicle["warnings"] += [slowed] if slowed else []
            for line in self.vehicle["warnings"]:   # into summary.json's warnings too (the run flow's)
                warnings.warn(line, VehicleWarning, stacklevel=1)
        summary.metrics = metrics.compute(data, self.road, result.status, sc.costs.cocontraction_time_factor,
                                          sc.experiment.amplitude_window, cones=self.cones, driver_values=driver,
                                          follows_road=follows_road(driver))
        if self.extra_metrics is not None and ok:
            summary.metrics.update(self.extra_metrics(summary))
        if self.coupling is not None:
            self.coupling.record(summary, data, result)
        if sc.experiment.analysis and ok:
            from ..feel import iso_tests    # ISO steering-feel scenarios only
            try:
                summary.metrics.update(iso_tests.metrics(sc, data, summary.record["parameters"]))
            except ValueError as err:       # e.g. too few settled cycles: the run stands, the analysis not
                summary.record["analysis_error"] = str(err)

    def files(self, summary: RunSummary, result, staging: Path):
        sc, data = self.sc, self.data
        write_json(staging / UNITS_FILE, self.units, indent=1)
        if not self.plots or data is None or not len(data["time"]):
            return
        from ..results.plots import plot_run
        driver = summary.record["parameters"]["driver"]
        plot_run(data, self.road if follows_road(driver) else None, self.cones, sc.name, staging, driver,
                 status=status_note(summary))
        if sc.experiment.analysis and "analysis_error" not in summary.record and summary.status is Status.OK:
            from ..results.plots import plot_feel
            plot_feel(data, sc.experiment.analysis, summary.metrics, sc.name, staging, sc.experiment.amplitude_window)


def status_note(summary: RunSummary) -> str:
    """What every plot of a run that did not end ok says of it ("" for an ok run)."""
    if summary.status is Status.OK:
        return ""
    return f"{summary.status.value.upper()} at t = {summary.t_end or 0.0:.2f} s (partial run)"


def column_units(execution, fmu_dir: Path) -> dict:
    """results.csv column -> its unit as the model descriptions declare it ("1": none, "" where
    an FMU declares none): time in s, an FMU's own output its unit, a port of a swapped vehicle
    (mapped with a factor into our axes and units) the unit of the same port of our bicycle."""
    units = {"time": "s"}
    columns = execution.recorded_columns()[0]
    for name, inst in execution.system.instances.items():
        ours = ModelDescription.read(fmu_path(fmu_dir, name)) if inst.ports else None
        model = ModelDescription.read(inst.fmu)
        for column in (c for c in columns if c.startswith(f"{name}.")):
            port = column[len(name) + 1:]
            v = ours.variables.get(port) if port in inst.ports else model.variables.get(port)
            units[column] = (v.unit or (v.declaredType.unit if v.declaredType else "") or "") if v else ""
    return units
