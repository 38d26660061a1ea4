"""What a user reads from the command line (issue 24): did-you-mean for every name typed, the
studies in cosim list, --version, help on every option, Booleans explained, a quiet exit on a
closed pipe, a progress line on a terminal only, the units of results.csv, the ISO verdict in
words, no path metrics where the driver follows an imposed angle."""
import argparse
import csv
import io
import json
import os
import subprocess
import sys

import pytest

from cosim import cli
from cosim.runner import stopping


def run_cli(capsys, *args):
    code = cli.main(list(args))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def one_line(code, err):
    assert code == 2 and len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    return err.strip()


@pytest.mark.parametrize("args, suggestion", [
    (("run", "dlc80"), "did you mean 'dlc_80'?"),
    (("export", "lane_keeping_relaxd", "--ssp", "x.ssp"), "did you mean 'lane_keeping_relaxed'?"),
    (("sweep", "table7", "--out", "o"), "did you mean 'table6'?"),
    (("optimize", "drivr", "--out", "o"), "did you mean 'driver'?"),
    (("run", "dlc_80", "--set", "drivr.u_cc=0.5"), "did you mean 'driver.u_cc=0.5'?"),
    (("run", "dlc_80", "--set", "driver.enable_reflexs=false"), "did you mean 'enable_reflexes'"),
])
def test_every_name_a_user_types_gets_a_did_you_mean(capsys, tmp_path, monkeypatch, fmu_dir, args, suggestion):
    monkeypatch.chdir(tmp_path)
    code, _, err = run_cli(capsys, *args, *(("--fmus", str(fmu_dir)) if args[0] == "run" else ()))
    assert suggestion in one_line(code, err)


def test_a_parameter_suggestion_names_only_what_can_be_set(capsys, fmu_dir):
    code, _, err = run_cli(capsys, "run", "dlc_80", "--fmus", str(fmu_dir), "--set", "driver.enable_reflexs=false")
    assert "T_reflex" not in one_line(code, err)                    # an output: --set cannot set it


@pytest.mark.parametrize("value", ["0", "1", "yes", '"true"'])
def test_a_boolean_given_as_anything_else_says_what_a_boolean_is(capsys, fmu_dir, value):
    code, _, err = run_cli(capsys, "run", "dlc_80", "--fmus", str(fmu_dir), "--set", f"driver.enable_reflexes={value}")
    line = one_line(code, err)
    assert "is not a Boolean" in line and "write true or false" in line


def test_cosim_list_shows_the_studies_and_no_column_runs_into_the_next(capsys):
    code, out, _ = run_cli(capsys, "list")
    assert code == 0
    lines = out.splitlines()
    first = [line.split()[0] for line in lines]
    assert {"sweeps/table6.toml", "sweeps/steering_feel.toml", "optimizations/driver.toml",
            "optimizations/steering.toml"} <= set(first)
    assert first.index("sweeps/table6.toml") > first.index("weave_100")     # scenarios first
    circle = next(line for line in lines if line.startswith("steady_state_circle "))
    assert "(beyond the thesis)  Constant speed" in circle                   # before: "...thesis)Constant"
    dlc = next(line for line in lines if line.startswith("dlc_80 "))
    assert "6.1, Fig. 20-21  " in dlc and "  ISO 3888-1 double lane change" in dlc


def test_version(capsys):
    with pytest.raises(SystemExit) as done:
        cli.main(["--version"])
    assert done.value.code == 0 and capsys.readouterr().out.startswith("cosim (nms-cosim) ")


def _subparsers(parser):
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return action.choices


def test_every_option_has_help_and_the_step_gives_its_default_and_limit(capsys, monkeypatch):
    seen = {}

    def capture(self, *args, **kwargs):          # the parser main() builds, without parsing
        seen["parser"] = self
        raise SystemExit(0)
    monkeypatch.setattr(cli._Parser, "parse_args", capture)
    with pytest.raises(SystemExit):
        cli.main([])
    for name, sub in _subparsers(seen["parser"]).items():
        for action in sub._actions:
            if not isinstance(action, argparse._HelpAction):
                assert action.help and action.help != argparse.SUPPRESS, (name, action.dest)
    step = next(a for a in _subparsers(seen["parser"])["run"]._actions if a.dest == "step").help
    assert "1 ms" in step and "4 ms" in step


def test_a_closed_pipe_ends_quietly(tmp_path):
    """cosim list into a reader that is gone (| head -1 at its worst), five times: never a
    BrokenPipeError traceback (before: 5 in 5 here, 2 in 5 with head), exit 141 as a shell tool."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    for _ in range(5):
        p = subprocess.Popen([sys.executable, "-m", "cosim", "list"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             env=env, cwd=tmp_path)
        p.stdout.close()                             # the reader goes away before the first line
        err = p.stderr.read().decode()
        code = p.wait(timeout=60)
        assert err == "" and code == cli.PIPE_CLOSED_EXIT, (code, err)


class FakeExecution:
    def __init__(self):
        self.calls = []
        self.step_finished = self.calls.append


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_the_progress_line_shows_on_a_terminal_only_and_adds_nothing_per_step_elsewhere(monkeypatch):
    execution = FakeExecution()
    original = execution.step_finished
    monkeypatch.setattr(sys, "stderr", io.StringIO())            # a pipe or a file
    with stopping.progress_line(execution, 10.0, "dlc_80"):
        assert execution.step_finished is original              # not wrapped: no work per step
    assert sys.stderr.getvalue() == ""
    monkeypatch.setattr(sys, "stderr", Terminal())
    monkeypatch.setattr(stopping, "PROGRESS_DELAY", 0.0)
    with stopping.progress_line(execution, 10.0, "dlc_80"):
        for k in range(1001):
            execution.step_finished(k * 0.01)
    assert execution.step_finished is original and len(execution.calls) == 1001   # every step still asked
    shown = sys.stderr.getvalue()
    assert "dlc_80:" in shown and "t = 9.9 of 10 s" in shown


def test_results_csv_has_its_units_beside_it_and_an_imposed_angle_gets_no_path_metrics(capsys, tmp_path, fmu_dir):
    out = tmp_path / "ff"
    code, stdout, _ = run_cli(capsys, "run", "ff_step", "--out", str(out), "--fmus", str(fmu_dir), "--no-plots",
                              "--set", "scenario.duration=0.5", "--output-interval", "0.05")
    assert code == 0
    with open(out / "results.csv", newline="") as f:
        header = next(csv.reader(f))
    units = json.loads((out / "results.units.json").read_text())
    assert list(units) == header
    assert units["time"] == "s" and units["driver.T_hand"] == "N.m" and units["steering.sw_angle"] == "rad"
    assert units["vehicle.X"] == "m" and units["vehicle.yaw_rate"] == "rad/s"
    metrics = json.loads(stdout)
    for path_metric in ("max_abs_lateral_error_m", "J_P", "cones_struck", "iso3888_1"):
        assert path_metric not in metrics                        # the driver follows the step, not a road
    assert "J_MW" in metrics and "J_PW" in metrics


def test_a_lane_change_says_why_it_fails_iso_3888_1_in_its_summary(capsys, tmp_path, fmu_dir):
    code, stdout, _ = run_cli(capsys, "run", "dlc_80", "--out", str(tmp_path / "d"), "--fmus", str(fmu_dir),
                              "--no-plots", "--output-interval", "0.05")
    m = json.loads(stdout)
    assert code == 0 and m["iso3888_1"] == "fail" and m["cones_struck"] == 14
    assert m["iso3888_1_reason"].startswith("fail: the 4.7 m x 1.85 m body struck 14 of the 44 cones "
                                            "(9 on lane 2's left edge, 5 on lane 3's right edge)")
