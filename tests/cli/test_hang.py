"""A run that hangs inside an FMU can always be stopped: `cosim run dlc_80 --vehicle MAPPING`
with CBicycleHang (tests/fixtures/c_vehicle, variant "hang"), whose first fmi2DoStep that ends
after fault_time sleeps in C for ever, in real processes.

While the main thread is in C code Python's signal handlers never run; the command line's
watchdog (cosim/interrupt.py) sees the signal through the wake-up fd and, when the main thread is
still in the same FMU call GRACE_SECONDS later, ends the run from its own thread. What must hold:
- SIGINT and SIGTERM end the process within ~5 s with 130 / 143 and one line on stderr naming
  the instance and the call it hangs in;
- the output folder holds the results so far: results.csv up to the hang, summary.json strict
  JSON "interrupted", partial, its message naming vehicle.fmi2DoStep; no staging folder, no lock;
- --timeout ends a run that exceeds it as "failed" (exit 4), hung or not, the results so far kept;
- a hang before the first sample (here: in the identification of the swapped vehicle) leaves
  the earlier results untouched.
"""
from __future__ import annotations

import csv
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cosim import cli, interrupt
from cosim.master.model_description import file_digest
from cosim.nms.vehicles import identify
from cosim.nms.vehicles.mapping import load_vehicle_swap

from build_c_vehicle import build_c_vehicle_fmu
from c_vehicle_mapping import mapping_text

ROOT = Path(__file__).resolve().parents[2]
HANG_AT = 1.0                 # fault_time: the step that ends after 1 s never returns
INTERVAL = 0.05               # --output-interval
ENDS_WITHIN = interrupt.GRACE_SECONDS + 2.0       # "within a few seconds": the grace and some slack


@pytest.fixture(scope="module")
def hanging(tmp_path_factory):
    """(folder, the mapping of CBicycleHang with [identified] of the clean CBicycle under its key,
    so that the scenario run is the first to step it past fault_time)."""
    folder = tmp_path_factory.mktemp("c_vehicle_hang")
    clean, hang = build_c_vehicle_fmu(folder, "iso"), build_c_vehicle_fmu(folder, "hang")
    (folder / "clean.toml").write_text(mapping_text(clean.name))
    result = identify.equivalent_bicycle(load_vehicle_swap(str(folder / "clean.toml")), file_digest(clean),
                                         cache=folder / "identified")
    mapping = folder / "hang.toml"
    mapping.write_text(mapping_text(hang.name) + f"fault_time = {HANG_AT!r}\n")
    swap, sha = load_vehicle_swap(str(mapping)), file_digest(hang)
    identify.write_identified(swap, {**result, "key": swap.key(sha)}, sha, "test")
    return folder, mapping


def cosim(args, tmp_path) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(ROOT), NMS_COSIM_CACHE_DIR=str(tmp_path / "cache"))
    return subprocess.Popen([sys.executable, "-m", "cosim", *args], env=env, cwd=tmp_path, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)


def run_args(mapping, fmu_dir, out, *extra):
    return ["run", "dlc_80", "--vehicle", str(mapping), "--fmus", str(fmu_dir), "--out", str(out), "--no-plots",
            "--output-interval", str(INTERVAL), *extra]


def cpu_ticks(pid: int) -> int:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return int(fields[11]) + int(fields[12])              # utime + stime


def wait_until_hung(p: subprocess.Popen, out: Path, timeout: float = 120.0):
    """The run has started (its staging folder exists) and the process uses no CPU for 0.5 s:
    it sleeps in the FMU's fmi2DoStep."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert p.poll() is None, p.communicate()
        if list(out.glob(".staging-*/summary.json")):
            before = cpu_ticks(p.pid)
            time.sleep(0.5)
            if cpu_ticks(p.pid) == before:
                return
        else:
            time.sleep(0.1)
    raise AssertionError("the run did not reach the hang in time")


def one_line(stderr: str) -> str:
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in stderr, stderr
    return lines[0]


def strict_json(path: Path) -> dict:
    def refuse(constant):
        raise ValueError(f"{path}: {constant} is not JSON")
    return json.loads(path.read_text(), parse_constant=refuse)


def assert_partial_results(out: Path, status: str, *fragments):
    summary = strict_json(out / "summary.json")
    assert summary["status"] == status and summary["partial"] is True, summary
    for fragment in fragments:
        assert fragment in summary["message"], summary["message"]
    with open(out / "results.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0][0] == "time" and len(rows) > 1
    assert all(math.isfinite(float(x)) for row in rows[1:] for x in row)
    assert float(rows[-1][0]) == pytest.approx(summary["t_end"], abs=INTERVAL + 1e-9)
    assert not list(out.glob(".staging-*")) and not (out / ".cosim.lock").exists()
    return summary


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_ends_a_run_that_hangs_in_an_fmu_and_keeps_its_results(hanging, fmu_dir, tmp_path, sig):
    _, mapping = hanging
    out = tmp_path / "out"
    p = cosim(run_args(mapping, fmu_dir, out), tmp_path)
    wait_until_hung(p, out)
    t0 = time.monotonic()
    os.killpg(p.pid, sig) if sig == signal.SIGINT else p.send_signal(sig)    # Ctrl-C hits the group
    try:
        _, stderr = p.communicate(timeout=30)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
    took = time.monotonic() - t0
    assert p.returncode == 128 + sig, stderr
    assert took < ENDS_WITHIN, f"{took:.1f} s"
    line = one_line(stderr)
    assert line.startswith(f"cosim: interrupted by {sig.name} in vehicle.fmi2DoStep"), line
    assert f"partial results in {out}" in line, line
    summary = assert_partial_results(out, "interrupted", sig.name, "vehicle.fmi2DoStep")
    assert summary["t_end"] == pytest.approx(HANG_AT, abs=2e-3)


def test_the_timeout_ends_a_run_that_hangs_as_failed(hanging, fmu_dir, tmp_path):
    _, mapping = hanging
    out = tmp_path / "out"
    t0 = time.monotonic()
    p = cosim(run_args(mapping, fmu_dir, out, "--timeout", "4"), tmp_path)
    try:
        _, stderr = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
    took = time.monotonic() - t0
    assert p.returncode == 4, stderr
    assert 4.0 <= took < 4.0 + ENDS_WITHIN, f"{took:.1f} s"
    line = one_line(stderr)
    assert line.startswith("cosim: failed: timeout after 4 s in vehicle.fmi2DoStep"), line
    assert_partial_results(out, "failed", "timeout after 4 s", "vehicle.fmi2DoStep")


def test_a_hang_before_the_first_sample_leaves_the_earlier_results(hanging, fmu_dir, tmp_path):
    """Without [identified] the swapped vehicle is identified first, and hangs there: no run has
    a sample to show, so the folder keeps the earlier run's files as they were."""
    folder, _ = hanging
    mapping = tmp_path / "hang_unidentified.toml"
    mapping.write_text(mapping_text(str(folder / "CBicycleHang.fmu")) + "fault_time = 0.5\n")
    out = tmp_path / "out"
    out.mkdir()
    (out / "results.csv").write_text("time\n0\n")
    before = {q.name: q.read_bytes() for q in out.iterdir()}
    p = cosim(run_args(mapping, fmu_dir, out), tmp_path)
    deadline = time.monotonic() + 120
    while True:                                     # hung: no CPU used for 0.5 s
        assert p.poll() is None and time.monotonic() < deadline, p.communicate()
        ticks = cpu_ticks(p.pid)
        time.sleep(0.5)
        if cpu_ticks(p.pid) == ticks:
            break
    p.send_signal(signal.SIGTERM)
    try:
        _, stderr = p.communicate(timeout=30)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
    assert p.returncode == 143, stderr
    line = one_line(stderr)
    assert "interrupted by SIGTERM in vehicle.fmi2DoStep" in line and "nothing written" in line, line
    assert {q.name: q.read_bytes() for q in out.iterdir()} == before


def test_the_timeout_ends_a_long_run_between_two_steps(fmu_dir, tmp_path, capsys):
    """No hang: the run stops at the next macro step after the timeout, failed, results kept."""
    out = tmp_path / "out"
    code = cli.main(["run", "dlc_80", "--fmus", str(fmu_dir), "--out", str(out), "--no-plots",
                     "--set", "scenario.duration=600", "--timeout", "1"])
    line = one_line(capsys.readouterr().err)
    assert code == 4, line
    assert line.startswith("cosim: failed: timeout after 1 s (--timeout) at t = "), line
    summary = assert_partial_results(out, "failed", "timeout after 1 s")
    assert 0 < summary["t_end"] < 600
    assert interrupt.STATE.pending is None          # the timeout ends with its command: later runs are not timed
    assert cli.main(["run", "dlc_80", "--fmus", str(fmu_dir), "--out", str(tmp_path / "again"), "--no-plots",
                     "--set", "scenario.duration=0.2"]) == 0


@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf", "1e9", "soon"])
def test_a_timeout_that_is_no_duration_is_refused(value, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["run", "dlc_80", "--timeout", value])
    assert exc.value.code == 2
    line = one_line(capsys.readouterr().err)
    assert "--timeout" in line and "fix:" in line, line


def test_the_timeout_ends_an_ssp_run_of_cosim_simulate(fmu_dir, tmp_path, capsys):
    ssp = tmp_path / "dlc.ssp"
    assert cli.main(["export", "dlc_80", "--ssp", str(ssp), "--fmus", str(fmu_dir)]) == 0
    out = tmp_path / "out"
    capsys.readouterr()
    code = cli.main(["simulate", str(ssp), "--out", str(out), "--stop-time", "600", "--timeout", "1"])
    line = one_line(capsys.readouterr().err)
    assert code == 4 and line.startswith("cosim: failed: timeout after 1 s (--timeout) at t = "), line
    assert_partial_results(out, "failed", "timeout after 1 s")


def test_a_timeout_in_the_calibration_is_a_failed_run_not_bad_input(fmu_dir, tmp_path, capsys):
    """weave_100 finds its amplitude in runs before the run: the timeout ends those as failed
    (exit 4), nothing written."""
    out = tmp_path / "out"
    code = cli.main(["run", "weave_100", "--fmus", str(fmu_dir), "--out", str(out), "--no-plots", "--timeout", "0.001"])
    line = one_line(capsys.readouterr().err)
    assert code == 4 and line.startswith("cosim: failed: ") and "the run that finds the input amplitude" in line \
        and "timeout after 0.001 s" in line, line
    assert not (out / "results.csv").exists()
