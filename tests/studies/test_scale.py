"""Sweeps at scale: the run cache survives SIGKILL, and the executor does not change a number."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow
ROOT = Path(__file__).resolve().parents[2]

SWEEP = """
[sweep]
name = "small"
description = "a small sweep for the tests"
thesis = "6.5"

[[environment]]
name = "disturbance"
label = "5000 N"
scenario = "{scenario}"

[[plant]]
name = "linear"
label = "Linear tires"
set = []

[[parameter]]
name = "u_cc"
label = "u_cc"
target = "driver.u_cc"
values = [0.0, 0.25, 0.5, 0.75, 1.0]
reference = 0.0

[[parameter]]
name = "u_spin"
label = "u_spin"
target = "driver.u_spin"
values = [0.0, 0.5, 1.0]
reference = 0.0
"""


DISTINCT_RUNS = 7


@pytest.fixture(scope="module")
def small_sweep(tmp_path_factory):
    d = tmp_path_factory.mktemp("sweep")
    base = (ROOT / "scenarios" / "lane_keeping_relaxed.toml").read_text()
    scenario = d / "lk_short.toml"                      # the same lane keeping, 4 s long
    scenario.write_text(base.replace("duration = 8.0", "duration = 4.0")
                        .replace('reference = "lane_keeping_relaxed"', f'reference = "{scenario}"'))
    path = d / "small.toml"
    path.write_text(SWEEP.format(scenario=scenario))
    return path


def cosim(*args, **kw):
    return subprocess.run([sys.executable, "-m", "cosim", *args], capture_output=True, text=True, cwd=ROOT, **kw)


def test_sweep_killed_midway_resumes_to_the_same_table(small_sweep, fmu_dir, tmp_path):
    cache, out = tmp_path / "cache", tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "cosim", "sweep", str(small_sweep), "--out", str(out),
                             "--cache", str(cache), "--fmus", str(fmu_dir), "--workers", "1", "--no-progress"],
                            cwd=ROOT, start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.time() + 120
    while time.time() < deadline and len(list(cache.glob("*.json"))) < 3:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done_before = len(list(cache.glob("*.json")))
    # 8 cells + the reference run; the two cells at the reference values (u_cc 0, u_spin 0) are
    # the reference run itself: 7 distinct simulations
    assert 3 <= done_before < DISTINCT_RUNS           # killed midway
    resumed = cosim("sweep", str(small_sweep), "--out", str(out), "--cache", str(cache), "--fmus", str(fmu_dir),
                    "--workers", "1", "--no-progress")
    assert resumed.returncode == 0, resumed.stderr
    computed, cached = [int(w) for w in resumed.stdout.split() if w.isdigit()][1:3]
    assert cached >= done_before and computed == DISTINCT_RUNS - cached
    clean = cosim("sweep", str(small_sweep), "--out", str(tmp_path / "clean"), "--cache", str(tmp_path / "c2"),
                  "--fmus", str(fmu_dir), "--no-progress")
    assert clean.returncode == 0, clean.stderr
    assert (out / "table.md").read_text() == (tmp_path / "clean" / "table.md").read_text()
    assert (out / "results.csv").read_text() == (tmp_path / "clean" / "results.csv").read_text()


def test_dask_local_cluster_gives_the_same_table_as_the_local_pool(small_sweep, fmu_dir, tmp_path):
    from dask.distributed import LocalCluster

    from cosim.studies import sweep
    from cosim.studies.runs import Batch
    spec = sweep.load(str(small_sweep))
    with Batch(fmu_dir, tmp_path / "pool", workers=2, progress=False) as batch:
        local = sweep.run(spec, batch)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster:
        with Batch(fmu_dir, tmp_path / "dask", scheduler=cluster.scheduler_address, progress=False) as batch:
            distributed = sweep.run(spec, batch)
            assert batch.computed == DISTINCT_RUNS
    assert distributed == local
