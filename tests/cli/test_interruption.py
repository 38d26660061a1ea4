"""Interruption as users cause it: Ctrl-C (SIGINT to the whole process group), SIGTERM from a
job scheduler, SIGKILL from the OOM killer, at moments drawn at random (seeded), sent to
`cosim run` and to a sweep in real processes.

What must hold:
- `cosim run`: exit 130 / 143, one line on stderr; the folder holds either the earlier run's
  files untouched, or the new run's results so far with summary.json "interrupted" and partial;
  never a NaN, never a half-written summary, never a "running" status.
- sweep: exit 130 / 143 and one line; no worker outlives its parent (not even after SIGKILL of
  the parent); no temporary folder stays behind; nothing interrupted is cached, and the rerun
  prints the table of a clean run, byte for byte.
"""
from __future__ import annotations

import csv
import json
import math
import os
import random
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
RNG = random.Random(20261216)

SHORT = """[scenario]
name = "short_dlc"
description = "ISO 3888-1 at 80 km/h, the first seconds"
thesis = "6.1"
duration = {duration}
road = "iso3888_1"
"""

SWEEP = """[sweep]
name = "interrupted"
description = "a small sweep to interrupt"
thesis = "6.5"

[[environment]]
name = "lc"
label = "Lane change"
scenario = "{scenario}"

[[plant]]
name = "base"
label = "base"
set = []

[[parameter]]
name = "u_cc"
label = "u_cc"
target = "driver.u_cc"
values = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
reference = 0.0
"""


def cosim(args, env, **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "cosim", *args], env=env, cwd=env["CASE_DIR"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True, **kw)


@pytest.fixture
def env(tmp_path):
    """A process environment of its own: TMPDIR (to see leftovers), the run cache, and a marker
    that every child process inherits (to find workers that outlive their parent)."""
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    e = dict(os.environ, TMPDIR=str(tmp), NMS_COSIM_CACHE_DIR=str(tmp_path / "cache"),
             NMS_TEST_MARKER=uuid.uuid4().hex, CASE_DIR=str(tmp_path), PYTHONPATH=str(ROOT))
    return e


def processes_with(marker: str) -> list[int]:
    """Live processes whose environment holds the marker."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            if f"NMS_TEST_MARKER={marker}".encode() in (entry / "environ").read_bytes().split(b"\0"):
                status = (entry / "status").read_text()
                if "State:\tZ" not in status:
                    found.append(int(entry.name))
        except OSError:
            continue
    return found


def wait_gone(marker: str, timeout: float = 10.0) -> list[int]:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        alive = processes_with(marker)
        if not alive:
            return []
        time.sleep(0.2)
    return processes_with(marker)


def one_line(stderr: str) -> str:
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert len(lines) == 1, stderr
    assert "Traceback" not in stderr
    return lines[0]


def assert_results_sane(out: Path, t_end: float):
    with open(out / "results.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0][0] == "time" and len(rows) > 1
    assert all(math.isfinite(float(x)) for row in rows[1:] for x in row)
    assert float(rows[-1][0]) == pytest.approx(t_end, abs=0.051)


def interrupted_while_python_starts(returncode: int, sig: signal.Signals, stderr: str) -> bool:
    """The signal came before any of our code ran: killed before Python installed its handlers, or
    Python's own start-up (the site module) died of the KeyboardInterrupt with a fatal error."""
    if returncode == -sig:
        return True
    return (sig == signal.SIGINT and returncode == 1 and "init_import_site" in stderr
            and "KeyboardInterrupt" in stderr)


def strict_json(path: Path) -> dict:
    def refuse(constant):
        raise ValueError(f"{path}: {constant} is not JSON")
    return json.loads(path.read_text(), parse_constant=refuse)


# -- cosim run ----------------------------------------------------------------------------------
RUN_MOMENTS = [(sig, round(RNG.uniform(lo, hi), 2)) for sig in (signal.SIGINT, signal.SIGTERM)
               for lo, hi in ((0.05, 0.6), (0.6, 2.5), (2.5, 6.0))]


@pytest.mark.parametrize("sig, delay", RUN_MOMENTS, ids=[f"{s.name}-{d}s" for s, d in RUN_MOMENTS])
def test_an_interrupted_run_keeps_its_results_or_the_earlier_ones(env, tmp_path, fmu_dir, sig, delay):
    out = tmp_path / "out"
    args = ["run", "dlc_80", "--out", str(out), "--fmus", str(fmu_dir), "--no-plots", "--output-interval", "0.05"]
    earlier = cosim(args + ["--set", "scenario.duration=0.5"], env)
    assert earlier.wait(120) == 0, earlier.stderr.read()
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    p = cosim(args + ["--set", "scenario.duration=60"], env)
    time.sleep(delay)
    os.killpg(p.pid, sig) if sig == signal.SIGINT else p.send_signal(sig)    # Ctrl-C hits the group
    _, stderr = p.communicate(timeout=120)
    if interrupted_while_python_starts(p.returncode, sig, stderr):
        assert delay < 0.6
    else:
        assert p.returncode == 128 + sig, stderr
        assert f"interrupted by {sig.name}" in one_line(stderr)
    summary = strict_json(out / "summary.json")
    if summary.get("status") == "interrupted":               # the new run had samples to show
        assert summary["partial"] is True and 0 <= summary["t_end"] < 60        # t = 0 is a sample too
        assert_results_sane(out, summary["t_end"])
    else:                                                    # nothing to show: the earlier run stands
        assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert not list(out.glob(".staging-*")) and not (out / ".cosim.lock").exists()
    assert not processes_with(env["NMS_TEST_MARKER"])


def test_a_killed_run_leaves_the_earlier_results_and_the_next_run_cleans_up(env, tmp_path, fmu_dir):
    out = tmp_path / "out"
    args = ["run", "dlc_80", "--out", str(out), "--fmus", str(fmu_dir), "--no-plots", "--output-interval", "0.05"]
    assert cosim(args + ["--set", "scenario.duration=0.5"], env).wait(120) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    p = cosim(args + ["--set", "scenario.duration=60"], env)
    time.sleep(4.0)
    p.send_signal(signal.SIGKILL)
    p.wait(30)
    assert strict_json(out / "summary.json")["status"] == "ok"                    # never "running"
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file() and p.name != ".cosim.lock"} == before
    again = cosim(args + ["--set", "scenario.duration=0.5"], env)
    assert again.wait(120) == 0, again.stderr.read()
    assert not list(out.glob(".staging-*")) and not (out / ".cosim.lock").exists()


def test_a_second_run_into_the_same_folder_is_refused_while_the_first_runs(env, tmp_path, fmu_dir):
    out = tmp_path / "out"
    args = ["run", "dlc_80", "--out", str(out), "--fmus", str(fmu_dir), "--no-plots"]
    first = cosim(args + ["--set", "scenario.duration=20"], env)
    deadline = time.monotonic() + 60
    while not (out / ".cosim.lock").exists() and time.monotonic() < deadline:
        time.sleep(0.1)
    second = cosim(args + ["--set", "scenario.duration=0.5"], env)
    _, stderr = second.communicate(timeout=120)
    assert second.returncode == 2
    line = one_line(stderr)
    assert "--out" in line and "another cosim command is writing into this folder" in line and "fix:" in line
    os.killpg(first.pid, signal.SIGINT)
    first.communicate(timeout=120)
    assert first.returncode == 130
    summary = strict_json(out / "summary.json")
    assert summary["status"] == "interrupted" and summary["duration"] == 20.0   # the first run's, whole
    assert_results_sane(out, summary["t_end"])


# -- a sweep ------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def sweep_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("sweep_files")
    (d / "short_dlc.toml").write_text(SHORT.format(duration=4.0))
    (d / "sweep.toml").write_text(SWEEP.format(scenario=d / "short_dlc.toml"))
    return d / "sweep.toml"


@pytest.fixture(scope="module")
def clean_table(sweep_files, fmu_dir, tmp_path_factory):
    """The table of an uninterrupted sweep, from an empty cache."""
    d = tmp_path_factory.mktemp("clean_sweep")
    e = dict(os.environ, TMPDIR=str(d), NMS_COSIM_CACHE_DIR=str(d / "cache"), CASE_DIR=str(d), PYTHONPATH=str(ROOT),
             NMS_TEST_MARKER=uuid.uuid4().hex)
    p = cosim(["sweep", str(sweep_files), "--out", str(d / "out"), "--fmus", str(fmu_dir), "--workers", "2",
               "--no-progress"], e)
    _, stderr = p.communicate(timeout=600)
    assert p.returncode == 0, stderr
    return (d / "out" / "results.csv").read_bytes()


# moments after the first run is in the cache (so that some are done), within the next half
# second (12 runs of 0.5 to 2 s on 2 workers: many still to do, however fast the machine)
SWEEP_MOMENTS = [(signal.SIGINT, round(RNG.uniform(0.0, 0.5), 2)), (signal.SIGTERM, round(RNG.uniform(0.0, 0.5), 2)),
                 (signal.SIGKILL, round(RNG.uniform(0.0, 0.5), 2))]


def after_first_cached_run(cache: Path, process: subprocess.Popen, delay: float, timeout: float = 300.0):
    """Wait until the study has cached its first run, then `delay` seconds: a moment mid-study
    defined by its progress, not by the machine's speed."""
    t0 = time.monotonic()
    while not list(cache.glob("*.json")):
        assert process.poll() is None, "the study ended before its first run was cached"
        assert time.monotonic() - t0 < timeout, "no run cached in time"
        time.sleep(0.02)
    time.sleep(delay)


@pytest.mark.slow
@pytest.mark.parametrize("sig, delay", SWEEP_MOMENTS, ids=[f"{s.name}-{d}s" for s, d in SWEEP_MOMENTS])
def test_an_interrupted_sweep_stops_its_workers_caches_nothing_interrupted_and_resumes_clean(
        env, tmp_path, fmu_dir, sweep_files, clean_table, sig, delay):
    out = tmp_path / "out"
    args = ["sweep", str(sweep_files), "--out", str(out), "--fmus", str(fmu_dir), "--workers", "2", "--no-progress"]
    p = cosim(args, env)
    after_first_cached_run(Path(env["NMS_COSIM_CACHE_DIR"]), p, delay)
    if sig == signal.SIGINT:
        os.killpg(p.pid, sig)            # Ctrl-C in a terminal: parent and workers alike
    else:
        p.send_signal(sig)               # a scheduler or the OOM killer: the parent alone
    _, stderr = p.communicate(timeout=120)
    if sig == signal.SIGKILL:
        assert p.returncode == -signal.SIGKILL
    else:
        assert p.returncode == 128 + sig, stderr
        assert f"interrupted by {sig.name}" in one_line(stderr)
    assert wait_gone(env["NMS_TEST_MARKER"]) == []                     # no orphaned worker
    cache = Path(env["NMS_COSIM_CACHE_DIR"])
    cached = list(cache.glob("*.json"))
    assert len(cached) < 12                                            # interrupted mid-sweep
    for entry in cached:                                               # only what simulations decided
        result = json.loads(entry.read_text())
        assert result["status"] == "ok", result
    again = cosim(args, env)
    _, stderr = again.communicate(timeout=600)
    assert again.returncode == 0, stderr
    assert (out / "results.csv").read_bytes() == clean_table
    assert not list(out.glob(".staging-*")) and not (out / ".cosim.lock").exists()
    leftovers = sorted(p.name for p in Path(env["TMPDIR"]).iterdir())
    assert leftovers in ([], [f"nms-cosim-{os.getuid()}"]), leftovers   # the shared FMU extraction only
    assert not list((Path(env["TMPDIR"]) / f"nms-cosim-{os.getuid()}" / "fmus").glob(".*"))


OPTIMISATION = """[optimize]
name = "interrupted"
description = "a small optimisation to interrupt"
thesis = "6.6"
base_set = []
moods = ["P"]

[[environment]]
name = "lc"
label = "Lane change"
scenario = "{scenario}"

[[parameter]]
name = "u_cc"
label = "u_cc"
target = "driver.u_cc"
bounds = [0.0, 1.0]
"""


@pytest.mark.slow
def test_an_interrupted_optimisation_ends_at_once_and_resumes_to_the_clean_optima(env, tmp_path, fmu_dir):
    """Its mood threads wait on runs: interrupted, it must stop its workers first instead of
    waiting for (and submitting) more runs, then a rerun finds the optima of a clean run."""
    (tmp_path / "shorter_dlc.toml").write_text(SHORT.format(duration=2.0))    # about 20 runs of 1 s
    study = tmp_path / "opt.toml"
    study.write_text(OPTIMISATION.format(scenario=tmp_path / "shorter_dlc.toml"))
    args = ["optimize", str(study), "--fmus", str(fmu_dir), "--workers", "2", "--no-progress"]
    clean_env = dict(env, NMS_COSIM_CACHE_DIR=str(tmp_path / "clean_cache"))
    clean = cosim(args + ["--out", str(tmp_path / "clean")], clean_env)
    assert clean.wait(900) == 0, clean.stderr.read()
    p = cosim(args + ["--out", str(tmp_path / "out")], env)
    after_first_cached_run(Path(env["NMS_COSIM_CACHE_DIR"]), p, round(RNG.uniform(0.0, 0.5), 2))
    os.killpg(p.pid, signal.SIGINT)
    t0 = time.monotonic()
    _, stderr = p.communicate(timeout=120)
    assert p.returncode == 130 and "interrupted by SIGINT" in one_line(stderr)
    assert time.monotonic() - t0 < 15                           # it ends, it does not run on
    assert wait_gone(env["NMS_TEST_MARKER"]) == []
    assert not (tmp_path / "out" / "optima.csv").exists()
    again = cosim(args + ["--out", str(tmp_path / "out")], env)
    assert again.wait(900) == 0, again.stderr.read()
    assert (tmp_path / "out" / "optima.csv").read_bytes() == (tmp_path / "clean" / "optima.csv").read_bytes()
