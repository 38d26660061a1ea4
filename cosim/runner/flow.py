"""The one run flow of the tool: a scenario run (cosim/nms/system/run.py) and an SSP run
(ssp_run.py) alike.

    summary = flow.execute(execution, stop_time, RunSummary.begin({...}), OutputFolder(out, "--out", owned=...),
                           analysis)

With an output folder: its lock is held for the run, results.csv is recorded (CsvRecorder)
and summary.json written ("running") into its staging folder; after the run summary.json is
written again with how it ended, and the folder is committed when the run has at least one
sample to show (complete, or "partial" with its status). A run that fails before its first
sample leaves the folder as it was. Without one, the run is in memory only.

numpy's warnings (inside the FMUs, in the metrics) go into the summary ("warnings"). Everything
after the run (the status, the analysis, the files, the commit) runs with signals deferred
(interrupt.deferred): a signal then is held back until the results are safe in the folder.

A run whose FMU call never returns is ended by the command line's watchdog (cosim/interrupt.py)
from its own thread: each run in progress is registered there (interrupt.STATE.runs) with the
one thing the watchdog may do to it, abandon it: status and message (interrupted, or failed by
the timeout, naming the FMU call), summary.json, the CSV so far, the folder committed when it
has a sample, its staging folder and lock removed. The main thread is then never to write
again (interrupt.hold_if_abandoned).
"""
from __future__ import annotations

import time
import warnings
from pathlib import Path
from typing import Protocol

from .. import interrupt
from ..master import CsvRecorder, Execution, Observer, RunResult
from .outputs import OutputFolder, write_json
from .stopping import stop_run
from .summary import RunSummary, Status

MAX_WARNINGS = 20


class Analysis(Protocol):
    """What a caller adds to the flow after the run, when the run has at least one sample."""

    def metrics(self, summary: RunSummary, result: RunResult) -> None:
        """Fill summary.metrics (and record e.g. an analysis error); its warnings are recorded."""

    def files(self, summary: RunSummary, result: RunResult, staging: Path) -> None:
        """Write files (plots) beside results.csv, with an output folder only."""


class SampleCount(Observer):
    """How many samples the observers after it were given."""

    def __init__(self):
        self.samples = 0

    def observe(self, t, values):
        self.samples += 1


def execute(execution: Execution, stop_time: float, summary: RunSummary, folder: OutputFolder | None = None,
            analysis: Analysis | None = None) -> RunSummary:
    """Run execution until stop_time (see the module docstring); folder: not yet entered (the
    flow holds it for the run). Fills summary in place and returns it: status, message, t_end,
    steps, wall_seconds, realtime_factor, partial (not ok), the analysis, warnings, written."""
    if folder is None:
        return _run(execution, stop_time, summary, None, analysis)
    with folder:
        return _run(execution, stop_time, summary, folder, analysis)


def _run(execution, stop_time, summary, folder, analysis):
    count = SampleCount()
    execution.observers.insert(0, count)
    recorder = None
    if folder is not None:
        recorder = CsvRecorder(folder.staged("results.csv"))
        execution.observers.insert(0, recorder)
        write_summary(folder.staging, summary)
    abandon = Abandon(execution, summary, folder, count, recorder)
    interrupt.STATE.runs.append(abandon)
    try:
        return _observed(execution, stop_time, summary, folder, analysis, count, abandon)
    finally:
        interrupt.STATE.runs.remove(abandon)


def _observed(execution, stop_time, summary, folder, analysis, count, abandon):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")         # numpy's warnings inside the FMUs: into the summary
        result = execution.run(until=stop_time)
        abandon.ended = True
        with interrupt.deferred():
            interrupt.hold_if_abandoned()
            record_result(summary, result)
            if count.samples and analysis is not None:
                analysis.metrics(summary, result)
            if caught:
                summary.record["warnings"] = sorted({f"{w.category.__name__}: {w.message}"
                                                     for w in caught})[:MAX_WARNINGS]
            if folder is not None and count.samples:
                if analysis is not None:
                    analysis.files(summary, result, folder.staging)
                write_summary(folder.staging, summary)
                folder.commit()
    summary.written = folder is not None and folder.committed
    return summary


def record_result(summary: RunSummary, result: RunResult):
    """How the run ended, into the summary; a status the tool does not know (an observer's own
    StopRun) is "stopped", with that status in the message."""
    try:
        summary.status, summary.message = Status(result.status), result.message
    except ValueError:
        summary.status, summary.message = Status.STOPPED, f"{result.status}: {result.message}"
    summary.t_end = result.t_end
    summary.record.update(steps=result.steps, wall_seconds=round(result.wall_seconds, 3),
                          realtime_factor=round(result.t_end / result.wall_seconds, 2) if result.wall_seconds else None)
    if summary.status is not Status.OK:
        summary.record["partial"] = True


def write_summary(folder: Path, summary: RunSummary):
    write_json(Path(folder) / "summary.json", summary.to_json(), indent=2)


class Abandon:
    """What the watchdog may do to a run whose main thread hangs in an FMU call (see the module
    docstring); called in the watchdog's thread, once, before the process ends."""

    def __init__(self, execution: Execution, summary: RunSummary, folder, count: SampleCount, recorder):
        self.execution, self.summary, self.folder = execution, summary, folder
        self.count, self.recorder = count, recorder
        self.ended = False                   # the execution is over: the analysis was running
        self.t0 = time.perf_counter()

    def __call__(self, hang: str):
        """hang: "instance.call" the main thread is in. (t, the folder committed or None)."""
        ex, summary = self.execution, self.summary
        if not self.ended:
            stop = stop_run(ex.time, hang)
            record_result(summary, RunResult(stop.status, stop.message, ex.time, time.perf_counter() - self.t0, ex.k))
        else:
            summary.record["incomplete"] = f"the analysis after the run did not finish: {hang} did not return"
        if self.folder is None:
            return ex.time, None
        try:
            if not self.count.samples:
                return ex.time, None
            if self.recorder is not None:
                self.recorder.stop(None)         # what was recorded, flushed
            write_summary(self.folder.staging, summary)
            self.folder.commit()
            return ex.time, self.folder.path
        finally:
            self.folder.__exit__(None, None, None)      # the staging folder and the lock removed
