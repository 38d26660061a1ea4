"""A wheel installs like any Python tool (issue 7): built from the working tree, installed into a
fresh virtual environment and run from a folder outside the clone, `cosim list`, `cosim build`
and `cosim run` find the shipped scenarios, FMU sources and study files; the FMUs go to the
per-user data folder and are the clone's FMUs (same bundle); the run cache code id is the clone's.

Fast and honest: the fresh venv (no --system-site-packages, no pip of its own) gets the wheel
with --no-deps from this interpreter's pip (pip --python), then a .pth file that makes the
already installed dependencies (fmpy, pythonfmu, numpy, ...) importable after its own
site-packages. .ci/run repeats the check with the dependencies installed from the index."""
from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import venv
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.slow


def copy_working_tree(dest: Path) -> Path:
    """The files git sees (tracked and untracked, not ignored): no stale build/ or egg-info."""
    listed = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=ROOT,
                            capture_output=True, check=True).stdout.decode().split("\0")
    for name in filter(None, listed):
        if (ROOT / name).is_file():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / name, dest / name)
    return dest


def run(args, **kw):
    return subprocess.run([str(a) for a in args], capture_output=True, text=True, timeout=600, **kw)


def fmu_members(fmu: Path) -> dict:
    """name -> bytes of every member but the binaries (the loader records the interpreter that
    built it), the model description without its generation stamp and guid."""
    with zipfile.ZipFile(fmu) as z:
        members = {n: z.read(n) for n in z.namelist() if not n.startswith("binaries/")}
    members["modelDescription.xml"] = re.sub(rb'(guid|generationDateAndTime)="[^"]*"', b"",
                                             members["modelDescription.xml"])
    return members


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(venv bin folder, environment of a user whose home is a temporary folder, source copy)."""
    tmp = tmp_path_factory.mktemp("wheel")
    src = copy_working_tree(tmp / "src")
    built = run([sys.executable, "-m", "pip", "wheel", src, "--no-deps", "-q", "-w", tmp / "dist"])
    assert built.returncode == 0, built.stderr
    wheel = next((tmp / "dist").glob("nms_cosim-*.whl"))
    venv.create(tmp / "venv", with_pip=False)
    python = tmp / "venv" / ("Scripts" if os.name == "nt" else "bin") / "python"
    inst = run([sys.executable, "-m", "pip", "--python", python, "install", "--no-deps", "-q", wheel])
    assert inst.returncode == 0, inst.stderr
    purelib = Path(run([python, "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"]).stdout.strip())
    ours = {sysconfig.get_path("purelib"), sysconfig.get_path("platlib")}
    (purelib / "_outer_environment.pth").write_text("\n".join(sorted(ours)) + "\n")
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("NMS_COSIM_", "XDG_", "PYTHON", "VIRTUAL_ENV"))}
    env.update(HOME=str(tmp / "home"), PATH=str(python.parent) + os.pathsep + env.get("PATH", ""))
    (tmp / "home").mkdir()
    (tmp / "work").mkdir()
    return python.parent, env, src, tmp


def test_the_wheel_lists_builds_and_runs_from_any_folder(installed):
    bin_dir, env, src, tmp = installed
    work, home = tmp / "work", tmp / "home"

    def cosim(*args):
        return run([bin_dir / "cosim", *args], cwd=work, env=env)

    where = run([bin_dir / "python", "-c", "import cosim, build_fmus, nms_models; "
                 "print(cosim.__file__, build_fmus.__file__, nms_models.__file__)"], cwd=work, env=env)
    assert where.returncode == 0 and str(ROOT) not in where.stdout, where.stdout + where.stderr
    assert all(str(tmp / "venv") in f for f in where.stdout.split())

    listed = cosim("list")
    assert listed.returncode == 0, listed.stderr
    assert {"dlc_80", "ff_step", "lane_keeping_relaxed", "hf_8Hz"} <= {line.split()[0] for line in listed.stdout.splitlines()}

    fmu_dir = home / ".local" / "share" / "nms-cosim" / "fmus"
    unbuilt = cosim("run", "dlc_80")                   # before the build: one line, where and the fix
    assert unbuilt.returncode == 2 and len(unbuilt.stderr.strip().splitlines()) == 1, unbuilt.stderr
    assert str(fmu_dir) in unbuilt.stderr and "cosim build" in unbuilt.stderr

    build = cosim("build")
    assert build.returncode == 0, build.stderr
    assert sorted(Path(p).name for p in build.stdout.split()) == ["DriverNMS.fmu", "SignalSource.fmu", "SteeringSystem.fmu",
                                                                           "VehicleBicycle.fmu"]
    assert all(Path(p).parent == fmu_dir for p in build.stdout.split())

    # the same FMUs as from the clone: same bundle (source hash), same resources and model description
    clone_fmus = tmp / "clone_fmus"
    from_clone = run([sys.executable, "build_fmus.py", "--out", clone_fmus], cwd=src)
    assert from_clone.returncode == 0, from_clone.stderr
    package = run([sys.executable, "-c", "from cosim import resources; print(resources.fmu_package())"],
                  cwd=src).stdout.strip()
    for name in ("DriverNMS.fmu", "SteeringSystem.fmu", "VehicleBicycle.fmu"):
        ours, theirs = fmu_members(fmu_dir / name), fmu_members(clone_fmus / name)
        assert any(f"resources/{package}/" in n for n in ours)
        assert ours == theirs, name

    ran = cosim("run", "dlc_80", "--no-plots", "--set", "scenario.duration=1", "--output-interval", "0.05")
    assert ran.returncode == 0, ran.stderr
    out = work / "results" / "dlc_80"
    rows = (out / "results.csv").read_text().splitlines()
    assert rows[0].startswith("time,") and len(rows) >= 20
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok" and Path(summary["fmus"]["driver"]["file"]).parent == fmu_dir
    assert any((home / ".cache" / "nms-cosim" / "runs").rglob("*.json"))   # the reference run, cached per user

    code = "from cosim.studies.runs import code_id; print(code_id())"
    assert run([bin_dir / "python", "-c", code], cwd=work, env=env).stdout == run([sys.executable, "-c", code], cwd=src).stdout

    studies = run([bin_dir / "python", "-c", "from cosim.studies import sweep, optimize\n"
                   "from cosim.studies.report.table6 import thesis_table6\n"
                   "print(len(sweep.load('sweeps/table6.toml').parameters), len(optimize.load('driver').parameters),"
                   " len(optimize.load('optimizations/steering.toml').parameters), len(thesis_table6()))"],
                  cwd=work, env=env)
    assert studies.returncode == 0 and all(int(n) > 0 for n in studies.stdout.split()), studies.stderr
