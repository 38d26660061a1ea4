"""Status (how a run ended, with its exit code) and RunSummary (summary.json as a typed object)."""
import json
import math
import pickle
import signal

import pytest

from cosim.runner.outputs import write_json
from cosim.runner.summary import RunSummary, Status


def test_every_status_has_its_exit_code():
    assert [s.exit_code() for s in (Status.OK, Status.UNCONTROLLABLE, Status.FAILED, Status.STOPPED)] == [0, 3, 4, 4]
    assert Status.INTERRUPTED.exit_code(signal.SIGTERM) == 143 and Status.INTERRUPTED.exit_code(signal.SIGINT) == 130
    assert Status.INTERRUPTED.exit_code() == 4                 # the signal unknown: as failed
    from cosim import cli
    assert {k: cli.STATUS_EXIT[k] for k in ("ok", "uncontrollable", "failed")} == {"ok": 0, "uncontrollable": 3,
                                                                                   "failed": 4}


def test_a_status_is_its_plain_string_everywhere():
    s = Status.UNCONTROLLABLE
    assert s == "uncontrollable" and Status("uncontrollable") is s
    assert str(s) == f"{s}" == "{}".format(s) == "uncontrollable"
    assert json.dumps({"status": s}) == '{"status": "uncontrollable"}' == json.dumps({"status": s}, indent=None)
    assert json.dumps([s], indent=1) == '[\n "uncontrollable"\n]'
    assert {"uncontrollable": 3}[s] == 3 and {s: 3}["uncontrollable"] == 3       # keys interchangeable
    assert "ok" in (Status.OK, Status.FAILED) and {"status": "ok"}["status"] == Status.OK
    assert pickle.loads(pickle.dumps(s)) is s
    with pytest.raises(ValueError):
        Status("diverged")


def scenario_like():
    return RunSummary.begin({"scenario": "x", "status": Status.RUNNING, "thesis": "5.1", "step": 0.001,
                             "metrics": {}, "parameters": {"driver": {}}})


def test_before_the_run_summary_json_is_its_head_in_order_and_running():
    summary = scenario_like()
    assert summary.status is Status.RUNNING and summary.t_end is None and not summary.written
    out = summary.to_json()
    assert list(out) == ["scenario", "status", "thesis", "step", "metrics", "parameters"]
    assert out["status"] == "running" and type(out["status"]) is str


def test_after_the_run_message_and_t_end_follow_the_head_then_what_the_record_gained():
    summary = scenario_like()
    summary.status, summary.message, summary.t_end = Status.FAILED, "t = 0.3 s: boom", 0.3
    summary.record.update(steps=30, wall_seconds=0.01, partial=True)
    summary.metrics = {"J_P": 1.5}
    summary.written = True
    out = summary.to_json()
    assert list(out) == ["scenario", "status", "thesis", "step", "metrics", "parameters", "message", "t_end",
                         "steps", "wall_seconds", "partial"]
    assert out["status"] == "failed" and type(out["status"]) is str and out["metrics"] == {"J_P": 1.5}
    assert "written" not in out                                 # about the folder, not the run


def test_metrics_are_in_summary_json_only_when_the_head_names_them():
    ssp = RunSummary.begin({"ssp": "a.ssp", "name": "a", "status": Status.RUNNING, "stop_time": 1.0})
    ssp.status, ssp.t_end = Status.OK, 1.0
    assert list(ssp.to_json()) == ["ssp", "name", "status", "stop_time", "message", "t_end"]
    assert ssp.metrics == {}


def test_summary_json_is_strict_and_reads_back_as_to_json(tmp_path):
    summary = scenario_like()
    summary.status, summary.t_end, summary.metrics = Status.OK, 1.0, {"x": math.nan, "y": 2.0}
    write_json(tmp_path / "summary.json", summary.to_json(), indent=2)
    back = json.loads((tmp_path / "summary.json").read_text())
    assert back["metrics"] == {"x": None, "y": 2.0} and back["status"] == "ok"
    assert list(back) == list(summary.to_json())


def test_reading_by_key_gives_the_attributes_and_the_record():
    """Kept deliberately (RunSummary's docstring): the tests and the report's pages read a
    summary as the record it is."""
    summary = scenario_like()
    summary.status, summary.message, summary.t_end, summary.written = Status.OK, "", 1.0, True
    assert summary["metrics"] is summary.metrics and summary["status"] is Status.OK == summary["status"]
    assert summary["written"] is True and summary["scenario"] == "x" and summary["t_end"] == 1.0
    assert summary.get("partial") is None and summary.get("partial", False) is False and "partial" not in summary
    assert "parameters" in summary and "written" in summary
    with pytest.raises(KeyError):
        summary["partial"]
    summary["metrics"]["J_P"] = 2.0                             # the same dict: an extra_metrics callback's view
    assert summary.metrics == {"J_P": 2.0}


def test_a_summary_travels_to_a_worker_and_back():
    summary = scenario_like()
    summary.status, summary.t_end = Status.UNCONTROLLABLE, 0.5
    back = pickle.loads(pickle.dumps(summary))
    assert back == summary and back.status is Status.UNCONTROLLABLE and back.to_json() == summary.to_json()
