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
"""
from __future__ import annotations

import warnings
from pathlib import Path
from typing import Protocol

from .. import interrupt
from ..master import CsvRecorder, Execution, Observer, RunResult
from .outputs import OutputFolder, write_json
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
    if folder is not None:
        execution.observers.insert(0, CsvRecorder(folder.staged("results.csv")))
        write_summary(folder.staging, summary)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")         # numpy's warnings inside the FMUs: into the summary
        result = execution.run(until=stop_time)
        with interrupt.deferred():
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
