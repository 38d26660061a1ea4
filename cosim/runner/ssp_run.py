"""Running an SSP on the master (cosim simulate): its numerics from the command line or the
SSD's default experiment, checked like a scenario's, then results.csv and summary.json."""
from __future__ import annotations

import math
from pathlib import Path

from ..master import FixedStepAlgorithm, UserError
from ..master.model_description import ModelDescription, file_digest
from ..master.ssp import SspModel, read_ssp
from ..master.ssp.common import ANNOTATION_TYPE, SSD_NAME
from . import flow, limits
from .outputs import OutputFolder
from .stopping import interruptible
from .summary import RunSummary, Status


def numerics(model: SspModel, stop_time=None, step=None, output_interval=None, allow_large=False):
    """(stop time, step, output interval): the arguments, else the SSD's default experiment;
    a run beyond the size limits (limits.py) refused unless allow_large."""
    where = f"{model.file}: {SSD_NAME}"
    ex = model.experiment
    if ex.start_time not in (None, 0.0):
        raise UserError(where, "DefaultExperiment.startTime", f"{ex.start_time:g} s: the master starts at 0",
                        "set startTime=\"0\" (or leave it out)")
    stop = stop_time if stop_time is not None else ex.stop_time
    if stop is None:
        raise UserError(where, "DefaultExperiment.stopTime", "no stop time",
                        "give --stop-time T or add stopTime to ssd:DefaultExperiment")
    h = step if step is not None else ex.step
    if h is None:
        raise UserError(where, f"DefaultExperiment annotation {ANNOTATION_TYPE} stepSize", "no macro step",
                        "give --step H or add the annotation (cosim export writes it)")
    if not (math.isfinite(stop) and stop > 0):
        raise UserError("--stop-time" if stop_time is not None else where, "stop time", f"{stop!r} is not > 0",
                        "give a positive stop time in s")
    if not (math.isfinite(h) and h > 0):
        raise UserError("--step" if step is not None else where, "step", f"{h!r} is not > 0", "give e.g. 0.001")
    limit = ex.max_stable_step            # the coupled system's, when the SSD says (cosim export does)
    if limit is not None and h > limit + 1e-12:
        raise UserError("--step" if step is not None else where, "step",
                        f"macro step {h:g} s exceeds the largest stable step {limit:g} s of this system "
                        f"(the SSD's DefaultExperiment annotation {ANNOTATION_TYPE} maxStableStep)",
                        f"use a step <= {limit:g} s")
    interval = output_interval if output_interval is not None else ex.output_interval
    interval = interval if interval is not None else h
    if interval < h - 1e-12:
        raise UserError("--output-interval" if output_interval is not None else where, "output interval",
                        f"{interval:g} s is shorter than the step {h:g} s", "give an output interval >= the step")
    columns = sum(len(ModelDescription.read(inst.fmu, where, f"{inst.name}.fmu").outputs())
                  for inst in model.system.instances.values())
    verdict = limits.assess(stop, h, interval, columns, allow_large)
    problems = verdict.problems if verdict.countable else ["cannot be counted"]
    if problems:
        raise UserError("--stop-time" if stop_time is not None else where, "stop time",
                        f"run too large: {'; '.join(problems)} (stop time {stop:g} s, step {h:g} s, "
                        f"output interval {interval:g} s)",
                        "shorten --stop-time, lengthen --step or --output-interval, or pass --allow-large")
    return stop, h, interval


def simulate(path, out, stop_time=None, step=None, output_interval=None, observers=(),
             allow_large=False) -> RunSummary:
    """Run an SSP on the master: out/results.csv (every Real output, instance.variable) and
    out/summary.json (flow.py). Returns the summary."""
    model = read_ssp(path)
    stop, h, interval = numerics(model, stop_time, step, output_interval, allow_large)
    execution = interruptible(model.system, FixedStepAlgorithm(h), interval, observers=list(observers))
    summary = RunSummary.begin({
        "ssp": str(model.file), "sha256": file_digest(model.file), "name": model.name, "status": Status.RUNNING,
        "stop_time": stop, "step": h, "output_interval": interval,
        "instances": {n: str(Path(i.fmu).name) for n, i in model.system.instances.items()},
        "start_values": {n: i.start_values for n, i in model.system.instances.items()},
        "ignored_connections": model.ignored_connections})
    return flow.execute(execution, stop, summary, OutputFolder(out, "--out", owned=("results.csv", "summary.json")))
