"""The one run flow (cosim/runner/flow.py) on trivial FMUs: results.csv and summary.json into
the staging folder, committed when the run has a sample to show; the analysis hook; warnings;
signals deferred after the run."""
import json

import numpy as np
import pytest

from cosim import interrupt
from cosim.master import FixedStepAlgorithm, Observer, StopRun, read_results
from cosim.master import slave as slave_module
from cosim.runner import flow
from cosim.runner.outputs import MANIFEST, OutputFolder
from cosim.runner.stopping import interruptible
from cosim.runner.summary import RunSummary, Status

H = 0.01                     # the macro step of these runs

OWNED = ("results.csv", "summary.json", "*.txt")


def head():
    return RunSummary.begin({"name": "trivial", "status": Status.RUNNING, "metrics": {}})


def execution(system, observers=(), **values):
    return interruptible(system(**values), FixedStepAlgorithm(H), H, observers=list(observers))


class Hook:
    """An analysis that notes what it saw and writes one file."""

    def __init__(self):
        self.calls = []

    def metrics(self, summary, result):
        self.calls.append(("metrics", summary.status, interrupt.STATE.deferring > 0))
        summary.metrics = {"t_end": result.t_end}

    def files(self, summary, result, staging):
        self.calls.append(("files", (staging / "results.csv").is_file()))
        (staging / "note.txt").write_text(f"{summary.status}\n")


def test_a_complete_run_writes_results_and_summary_and_commits(system, tmp_path):
    out, hook = tmp_path / "out", Hook()
    summary = flow.execute(execution(system), 1.0, head(), OutputFolder(out, "--out", owned=OWNED), hook)
    assert summary.status is Status.OK and summary.message == "" and summary.t_end == pytest.approx(1.0)
    assert summary.written and "partial" not in summary.record
    assert summary.record["steps"] == 100 and summary.record["wall_seconds"] >= 0
    assert "realtime_factor" in summary.record
    assert hook.calls == [("metrics", Status.OK, True), ("files", True)]
    on_disk = json.loads((out / "summary.json").read_text())
    assert on_disk == summary.to_json() and on_disk["metrics"] == {"t_end": pytest.approx(1.0)}
    assert list(on_disk) == ["name", "status", "metrics", "message", "t_end", "steps", "wall_seconds",
                             "realtime_factor"]
    t = read_results(out / "results.csv")
    assert len(t["time"]) == 101 and t["time"][-1] == pytest.approx(1.0)
    assert (out / "note.txt").read_text() == "ok\n"
    assert set(json.loads((out / MANIFEST).read_text())["files"]) == {"results.csv", "summary.json", "note.txt"}
    assert not list(out.glob(".staging-*")) and not (out / ".cosim.lock").exists()


def test_without_a_folder_the_run_is_in_memory_and_not_written(system):
    hook = Hook()
    summary = flow.execute(execution(system), 0.5, head(), None, hook)
    assert summary.status is Status.OK and not summary.written
    assert hook.calls == [("metrics", Status.OK, True)]              # no folder: no files


def test_a_run_that_fails_mid_way_keeps_its_results_marked_partial(system, tmp_path):
    out = tmp_path / "out"
    flow.execute(execution(system), 1.0, head(), OutputFolder(out, "--out", owned=OWNED), Hook())
    hook = Hook()
    summary = flow.execute(execution(system, fail_at=0.3), 1.0, head(), OutputFolder(out, "--out", owned=OWNED), hook)
    assert summary.status is Status.FAILED and "told to fail" in summary.message
    assert summary.record["partial"] is True and summary.written
    assert hook.calls[0] == ("metrics", Status.FAILED, True)
    t = read_results(out / "results.csv")
    assert t["time"][-1] == pytest.approx(0.3) == summary.t_end
    assert json.loads((out / "summary.json").read_text())["status"] == "failed"
    assert (out / "note.txt").read_text() == "failed\n"
    assert slave_module._SLAVES_BY_INSTANCE == {}


class RefuseToStart(Observer):
    def start(self, columns):
        raise StopRun("failed", "refused before the first sample")


def test_a_run_that_fails_before_its_first_sample_leaves_the_folder_untouched(system, tmp_path):
    out = tmp_path / "out"
    flow.execute(execution(system), 0.2, head(), OutputFolder(out, "--out", owned=OWNED), Hook())
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    hook = Hook()
    summary = flow.execute(execution(system, [RefuseToStart()]), 1.0, head(), OutputFolder(out, "--out", owned=OWNED),
                           hook)
    assert summary.status is Status.FAILED and "refused" in summary.message and summary.record["partial"] is True
    assert not summary.written and hook.calls == []
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert not list(out.glob(".staging-*")) and not (out / ".cosim.lock").exists()


class Warns(Observer):
    def observe(self, t, values):
        if t == 0.0:
            np.log(np.zeros(1))                      # RuntimeWarning: divide by zero


def test_numpy_warnings_go_into_the_summary(system, tmp_path):
    summary = flow.execute(execution(system, [Warns()]), 0.1, head(), OutputFolder(tmp_path, "--out", owned=OWNED))
    assert summary.record["warnings"] == ["RuntimeWarning: divide by zero encountered in log"]
    assert json.loads((tmp_path / "summary.json").read_text())["warnings"] == summary.record["warnings"]


class OwnStatus(Observer):
    def observe(self, t, values):
        if t > 0.25:
            raise StopRun("diverged", "x ran away")


def test_a_status_the_tool_does_not_know_is_stopped_with_that_status_in_the_message(system):
    summary = flow.execute(execution(system, [OwnStatus()]), 1.0, head())
    assert summary.status is Status.STOPPED and summary.message == "diverged: x ran away"
    assert summary.t_end == pytest.approx(0.26) and summary.record["partial"] is True
