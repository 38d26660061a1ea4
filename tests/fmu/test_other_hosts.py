"""The FMUs in hosts other than our master: a C host of ours (gcc, like tests/fixtures/c_vehicle),
with no environment at all (no LD_PRELOAD, no PYTHONPATH), and FMPy in fresh processes. Each
runs, frees and exits 0 every time; the C host also restores and deserialises the state."""
import math
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest

import build_fmus
from cosim.master import Slave
from cosim.nms.system.wiring import MODEL_OF

HOST_SOURCE = Path(__file__).resolve().parent / "c_host" / "host.c"
MODELS = tuple(MODEL_OF.values())
# model -> (output printed, input driven, amplitude of the sine)
PROBES = {"DriverNMS": ("T_hand", "sw_angle", 0.1), "SteeringSystem": ("sw_angle", "T_hand", 2.0),
          "VehicleBicycle": ("Y", "delta_front", 0.01)}
STEPS, H = 1000, 1e-3
REPEATS = 3

needs_gcc = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    if shutil.which("gcc") is None:
        pytest.skip("needs gcc")
    exe = tmp_path_factory.mktemp("c_host") / "host"
    subprocess.run(["gcc", "-O1", "-Wall", f"-I{build_fmus._fmi2_headers()}", "-o", str(exe), str(HOST_SOURCE),
                    "-ldl", "-lm", "-lpthread"], check=True, capture_output=True)
    return exe


def extracted(folder, root) -> dict:
    """model -> the host's six arguments for it (the FMU of folder extracted below root, as a C
    tool would)."""
    args = {}
    for model, (out, inp, amplitude) in PROBES.items():
        path = folder / f"{model}.fmu"
        md = fmpy.read_model_description(str(path))
        vr = {v.name: v.valueReference for v in md.modelVariables}
        unzipped = fmpy.extract(str(path), unzipdir=str(root / model))
        args[model] = [str(unzipped), model, md.guid, str(vr[out]), str(vr[inp]), str(amplitude)]
    return args


@pytest.fixture(scope="module")
def fmu_args(fmu_dir, tmp_path_factory):
    return extracted(fmu_dir, tmp_path_factory.mktemp("extracted"))


def run_host(host, mode, models, fmu_args, cwd):
    argv = [str(host), str(STEPS), repr(H), mode] + [a for m in models for a in fmu_args[m]]
    return subprocess.run(argv, env={"PATH": "/usr/bin:/bin"}, cwd=cwd, capture_output=True, text=True, timeout=300)


def python_host_value(fmu_dir, model):
    """The same probe in this process through fmpy: the C host must print the same number."""
    out, inp, amplitude = PROBES[model]
    slave = Slave("python", fmu_dir / f"{model}.fmu")
    slave.instantiate()
    slave.initialize({}, "test")
    vr_in, vr_out = [slave.variables[inp].valueReference], [slave.variables[out].valueReference]
    for k in range(STEPS):
        slave.fmu.setReal(vr_in, [amplitude * math.sin(2.0 * math.pi * k * H)])
        slave.fmu.doStep(k * H, H)
    value = slave.fmu.getReal(vr_out)[0]
    slave.close()
    return value


def printed(stdout):
    return {line.split()[0]: [float(x) for x in line.split()[1:]] for line in stdout.splitlines()}


@needs_gcc
@pytest.mark.parametrize("models", [(m,) for m in MODELS] + [MODELS], ids=[*MODELS, "all_three"])
def test_c_host_without_environment_runs_frees_and_exits_0_every_time(host, fmu_args, fmu_dir, models, tmp_path):
    """Before: undefined symbol _Py_NoneStruct without LD_PRELOAD, and with it an abort at exit
    (free(): corrupted unsorted chunks) 8 of 8 times."""
    expected = {m: python_host_value(fmu_dir, m) for m in models}
    for _ in range(REPEATS):
        proc = run_host(host, "plain", models, fmu_args, tmp_path)
        assert proc.returncode == 0, proc.stderr[-2000:]
        assert {m: v[0] for m, v in printed(proc.stdout).items()} == expected


@needs_gcc
def test_c_host_restores_and_deserialises_the_state_bit_identically(host, fmu_args, tmp_path):
    proc = run_host(host, "state", MODELS, fmu_args, tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    values = printed(proc.stdout)
    assert set(values) == set(MODELS)
    for model, (first, second, third) in values.items():
        assert first != 0.0 and first == second == third, model


@needs_gcc
def test_c_host_may_step_each_fmu_from_a_worker_thread(host, fmu_args, fmu_dir, tmp_path):
    """Python started by the loader in the main thread; the three FMUs then step at once, each in
    a thread of its own (pythonfmu takes the interpreter lock per call)."""
    expected = {m: python_host_value(fmu_dir, m) for m in MODELS}
    proc = run_host(host, "threads", MODELS, fmu_args, tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert {m: v[0] for m, v in printed(proc.stdout).items()} == expected


FMPY_SCRIPT = """
import sys
from fmpy import simulate_fmu
for path in sys.argv[1:]:
    result = simulate_fmu(path, stop_time=0.5, output_interval=1e-3)
    assert abs(result["time"][-1] - 0.5) < 1e-9, path
print("ok")
"""


@pytest.mark.parametrize("models", [(m,) for m in MODELS] + [MODELS], ids=[*MODELS, "all_three"])
def test_fmpy_in_fresh_processes_exits_0_every_time(fmu_dir, models, tmp_path):
    paths = [str(fmu_dir / f"{m}.fmu") for m in models]
    for _ in range(REPEATS):
        proc = subprocess.run([sys.executable, "-c", FMPY_SCRIPT, *paths], cwd=tmp_path,
                              capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0 and proc.stdout.strip() == "ok", proc.stderr[-2000:]


def test_the_loader_is_the_fmu_binary_and_pythonfmus_sits_beside_it(fmu_dir):
    for model in MODELS:
        with zipfile.ZipFile(fmu_dir / f"{model}.fmu") as z:
            names = set(z.namelist())
        assert {f"binaries/linux64/{model}.so", "binaries/linux64/pythonfmu-export.so"} <= names


def test_without_the_loader_the_fmus_are_plain_pythonfmu_and_still_run_in_python_hosts(tmp_path, monkeypatch):
    built = build_fmus.build(tmp_path / "plain", loader=False)
    vehicle = next(p for p in built if p.stem == "VehicleBicycle")
    with zipfile.ZipFile(vehicle) as z:
        assert "binaries/linux64/pythonfmu-export.so" not in z.namelist()
    monkeypatch.chdir(tmp_path)
    result = fmpy.simulate_fmu(str(vehicle), stop_time=0.2, output_interval=1e-3)
    assert np.isclose(result["X"][-1], 0.2 * 80 / 3.6, rtol=1e-12)


ONE_AFTER_ANOTHER = """
import sys, fmpy
for model in sys.argv[2:]:
    result = fmpy.simulate_fmu(f"{sys.argv[1]}/{model}.fmu", stop_time=0.05)
    print(model, len(result))
"""


def test_fmpy_simulates_each_fmu_after_another_in_one_process(fmu_dir, tmp_path):
    """FMPy's simulate_fmu deletes each FMU's unzipped folder after its run; the FMUs share one
    bundled package, first imported from that folder: the next FMU must still load its modules
    (it failed to instantiate when the steering system came first)."""
    order = ["SteeringSystem", "SignalSource", "DriverNMS", "VehicleBicycle"]
    done = subprocess.run([sys.executable, "-c", ONE_AFTER_ANOTHER, str(fmu_dir), *order], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.split("\n")[:-1] == [f"{model} 51" for model in order]
