"""Standalone FMUs (cosim build --standalone): each carries its own Python, numpy and model, and
runs in a C host with an empty environment in a mount namespace that hides every Python of this
machine, all three in one process, with the numbers of the regular build; a Python host of the
same version lends its interpreter, another version is refused in one message. One standalone
build per test session."""
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

import build_fmus
from cosim.master import TimeSeries
from cosim.master.ssp import read_ssp
from cosim.nms import scenarios
from cosim.nms.system.ssp_export import export
from cosim.nms.system.wiring import MODEL_OF, SIGNAL_SOURCE
from cosim.runner import ssp_run

from tests.fmu.test_other_hosts import HOST_SOURCE, MODELS, STEPS, extracted, printed

pytestmark = [pytest.mark.slow, pytest.mark.skipif(sys.platform != "linux" or shutil.which("gcc") is None,
                                                   reason="the loader is built on Linux with gcc")]
WITHOUT_PYTHON = Path(__file__).resolve().parent / "c_host" / "without_python.sh"
MAX_SIZE = 30e6          # bytes: measured 23.0 MB each (numpy's OpenBLAS is 7.4 MB of it)


@pytest.fixture(scope="session")
def standalone_dir(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("standalone")
    build_fmus.build(out, standalone=True)
    return out


@pytest.fixture(scope="module")
def hosted(standalone_dir, fmu_dir, tmp_path_factory):
    """(the C host, the standalone FMUs' arguments, the regular FMUs' arguments)."""
    exe = tmp_path_factory.mktemp("c_host") / "host"
    subprocess.run(["gcc", "-O1", "-Wall", f"-I{build_fmus._fmi2_headers()}", "-o", str(exe), str(HOST_SOURCE),
                    "-ldl", "-lm", "-lpthread"], check=True, capture_output=True)
    return (exe, extracted(standalone_dir, tmp_path_factory.mktemp("standalone_x")),
            extracted(fmu_dir, tmp_path_factory.mktemp("regular_x")))


def c_host(exe, mode, args, cwd, wrap=()):
    """The C host on the three FMUs in one process, with an empty environment (under wrap)."""
    argv = [*wrap, str(exe), str(STEPS), "0.001", mode, *[a for m in MODELS for a in args[m]]]
    return subprocess.run(argv, env={}, cwd=cwd, capture_output=True, text=True, timeout=300)


def test_each_fmu_carries_a_trimmed_python_and_stays_small(standalone_dir):
    for model in (*MODEL_OF.values(), SIGNAL_SOURCE):
        fmu = standalone_dir / f"{model}.fmu"
        assert fmu.stat().st_size < MAX_SIZE, (model, fmu.stat().st_size)
        with zipfile.ZipFile(fmu) as z:
            names = z.namelist()
            stdlib = zipfile.ZipFile(z.open("resources/python/lib/python311.zip")).namelist()
        site = "resources/python/lib/python3.11/site-packages/"
        assert "resources/python/lib/libpython3.11.so.1.0" in names
        assert {f"{site}numpy/__init__.pyc", f"{site}pythonfmu/__init__.pyc"} <= set(names)
        assert "encodings/__init__.pyc" in stdlib and "json/__init__.pyc" in stdlib
        for left_out in ("/tests/", "/f2py/", "/tkinter/", "/idlelib/", "/ensurepip/", "/lib2to3/", "/pip/",
                         "_tkinter", ".pyi", "pythonfmu/resources/", "/include/"):
            assert not [n for n in names + ["/" + s for s in stdlib] if left_out in n], left_out


def test_in_a_c_host_without_environment_the_numbers_are_the_regular_builds(hosted, tmp_path):
    exe, standalone, regular_args = hosted
    regular, alone = c_host(exe, "plain", regular_args, tmp_path), c_host(exe, "plain", standalone, tmp_path)
    assert regular.returncode == 0 and alone.returncode == 0, alone.stderr[-2000:]
    assert printed(alone.stdout) == printed(regular.stdout) and set(printed(alone.stdout)) == set(MODELS)


needs_root = pytest.mark.skipif(os.geteuid() != 0 or shutil.which("unshare") is None,
                                reason="a mount namespace needs root and unshare")


@needs_root
@pytest.mark.parametrize("mode", ["plain", "state", "threads"])
def test_with_every_python_of_the_machine_hidden_all_three_run_in_one_process(mode, hosted, tmp_path):
    """unshare -m + without_python.sh: no pyenv, no /usr/lib/python3*, no python executable, no
    system libpython; the dynamic linker's log shows the only libpython is the FMU's own."""
    exe, standalone, regular_args = hosted
    expected = printed(c_host(exe, mode, regular_args, tmp_path).stdout)
    # in the namespace: nothing of Python left, else exit 9; then the host, its libraries logged
    hidden = ('test ! -e /root/.pyenv/versions && ! /usr/bin/python3 -c 1 2>/dev/null || exit 9; '
              f'exec env -i LD_DEBUG=libs LD_DEBUG_OUTPUT={tmp_path / "ld"} "$@"')
    done = c_host(exe, mode, standalone, tmp_path, wrap=["unshare", "-m", str(WITHOUT_PYTHON), "sh", "-c", hidden, "sh"])
    assert done.returncode == 0, done.stderr[-2000:]
    assert printed(done.stdout) == expected and set(expected) == set(MODELS)
    log = "".join(p.read_text() for p in tmp_path.glob("ld.*"))
    pythons = {line.split("init: ")[1].strip() for line in log.splitlines() if "calling init:" in line
               and "libpython" in line}
    assert len(pythons) == 1 and pythons.pop().startswith(standalone["DriverNMS"][0])


def test_fmpy_lends_its_python_of_the_same_version(standalone_dir, fmu_dir, tmp_path):
    script = ("import sys, numpy as np; from fmpy import simulate_fmu\n"
              "a = simulate_fmu(sys.argv[1], stop_time=0.5, output_interval=1e-3)\n"
              "b = simulate_fmu(sys.argv[2], stop_time=0.5, output_interval=1e-3)\n"
              "print(all(np.array_equal(a[n], b[n]) for n in a.dtype.names)); sys.stdout.flush()\n"
              "import os; os._exit(0)\n")
    for model in MODELS:
        done = subprocess.run([sys.executable, "-c", script, str(standalone_dir / f"{model}.fmu"),
                               str(fmu_dir / f"{model}.fmu")], cwd=tmp_path, capture_output=True, text=True, timeout=300)
        assert done.stdout.strip() == "True", (model, done.stderr[-2000:])


PY_HOST = Path(__file__).resolve().parent / "c_host" / "ctypes_host.py"


def other_python() -> str | None:
    """A Python 3.8+ of another minor version on this machine (pyenv), for the refusal."""
    for exe in sorted(Path("/root/.pyenv/versions").glob("3.*/bin/python3")):
        minor = exe.parent.parent.name.split(".")[1]
        if minor.isdigit() and int(minor) >= 8 and int(minor) != sys.version_info.minor:
            return str(exe)
    return None


def test_a_python_host_of_another_version_is_refused_in_one_message(hosted):
    exe = other_python()
    if exe is None:
        pytest.skip("no Python of another minor version here")
    directory, model, guid = hosted[1]["DriverNMS"][:3]
    done = subprocess.run([exe, str(PY_HOST), directory, model, guid], capture_output=True, text=True, timeout=120)
    lines = done.stdout.strip().splitlines()
    assert lines[0] == "NULL" and len(lines) == 2, done.stdout + done.stderr
    assert "this standalone FMU carries Python 3.11 (with numpy), but the host process runs Python 3." in lines[1]
    assert "one process holds one Python" in lines[1] and "run it in a host without Python" in lines[1]


def test_an_ssp_exported_with_standalone_fmus_carries_them_and_simulates_the_same(standalone_dir, fmu_dir, tmp_path):
    sets = ["scenario.duration=1"]
    results = {}
    for label, folder in (("standalone", standalone_dir), ("regular", fmu_dir)):
        ssp = tmp_path / f"{label}.ssp"
        export(scenarios.Scenario.load("lane_keeping_20", sets), ssp, folder)
        with zipfile.ZipFile(ssp) as z:
            assert z.read("resources/DriverNMS.fmu") == (folder / "DriverNMS.fmu").read_bytes()
        assert set(read_ssp(ssp).system.instances) == {"driver", "steering", "vehicle", "input0"}
        series = TimeSeries()
        assert ssp_run.simulate(ssp, tmp_path / label, observers=[series]).status.value == "ok"
        results[label] = series.table()
    assert all(np.array_equal(results["standalone"][c], results["regular"][c]) for c in results["regular"])
