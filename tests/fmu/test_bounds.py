"""FMUs that guard themselves (interpretation C9): every Real parameter declares the min / max /
nominal of the parameter table, and an FMU refuses a value outside them at
fmi2ExitInitializationMode, whoever the host: FMPy, a C host, libcosim, our master."""
import json
import math
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import fmpy
import pytest
from fmpy.validation import validate_fmu

import build_fmus
from cosim.cli import main
from cosim.master import Slave
from cosim.nms.system.wiring import MODEL_OF
from nms_models.driver import INTERNAL_COPY
from nms_models.parameters import BY_NAME

MODELS = tuple(MODEL_OF.values())
TABLE = {**BY_NAME, **INTERNAL_COPY}               # every Real parameter of the three FMUs
MESSAGE = "DriverNMS: u_cc = 5 is outside [0, 1]"
HOST_SOURCE = Path(__file__).resolve().parent / "c_host" / "host.c"


def _declared(text):
    return None if text is None else float(text)


@pytest.mark.parametrize("model", MODELS)
def test_every_real_parameter_declares_the_tables_min_max_and_nominal(fmu_dir, model):
    md = fmpy.read_model_description(str(fmu_dir / f"{model}.fmu"))
    reals = [v for v in md.modelVariables if v.type == "Real" and v.causality == "parameter"]
    assert reals and {v.name for v in reals} <= set(TABLE)
    assert all(v.variability == "fixed" for v in reals)     # checked once, at exit_initialization_mode
    for v in reals:
        p = TABLE[v.name]
        assert (_declared(v.min), _declared(v.max), _declared(v.nominal)) == (p.min, p.max, p.nominal), v.name
        assert p.nominal > 0 and p.admits(float(v.start)), v.name
        assert (v.min is None or float(v.min) <= float(v.start)) and (v.max is None or float(v.start) <= float(v.max))
    inputs = [v for v in md.modelVariables if v.causality == "input"]
    assert inputs and all(v.min is None and v.max is None for v in inputs)    # signals: no physical bound


@pytest.mark.parametrize("model", MODELS)
def test_fmpy_validation_is_clean(fmu_dir, model):
    assert validate_fmu(str(fmu_dir / f"{model}.fmu")) == []


@pytest.mark.parametrize("model, name, value, message", [
    ("VehicleBicycle", "m", 0.0, "VehicleBicycle: m = 0 is outside [1, 100000]"),
    ("VehicleBicycle", "m", 1e-300, "VehicleBicycle: m = 1e-300 is outside [1, 100000]"),
    ("VehicleBicycle", "vx", 1e12, "VehicleBicycle: vx = 1000000000000 is outside [0.1, 100]"),
    ("DriverNMS", "P_psi", 1e300, "DriverNMS: P_psi = 1e+300 is outside [0, 1000]"),
    ("VehicleBicycle", "pac_E", 1.5, "VehicleBicycle: pac_E = 1.5 is outside [-100, 1]"),
    ("SteeringSystem", "e", -100.0, "SteeringSystem: e = -100 is outside [0.1, 10000]"),
    ("DriverNMS", "im_m", -1.0, "DriverNMS: im_m = -1 is outside [1, 100000]"),
    ("DriverNMS", "n_visual_stages", 0.4, "DriverNMS: n_visual_stages = 0.4 is outside [1, 50]"),
    ("DriverNMS", "tau_visual", 1e-300, "DriverNMS: tau_visual = 1e-300 is outside [0.001, 5]"),
    ("DriverNMS", "road_x_start", math.inf, "DriverNMS: road_x_start = inf is outside [-1000000, 1000000]"),
    ("DriverNMS", "u_spin", math.nan, "DriverNMS: u_spin = nan is outside [0, 1]"),
])
def test_each_fmu_refuses_a_value_outside_its_bounds_naming_it(fmu_dir, model, name, value, message):
    slave = Slave("x", fmu_dir / f"{model}.fmu")
    slave.instantiate()
    with pytest.raises(Exception):
        slave.initialize({name: value}, "test")
    assert message in [m for _, m in slave.messages]
    slave.close()


def test_values_on_a_bound_pass(fmu_dir):
    slave = Slave("x", fmu_dir / "DriverNMS.fmu")
    slave.instantiate()
    slave.initialize({"u_cc": 1.0, "u_spin": 0.0, "n_visual_stages": 1.0, "K_gto": 0.0}, "test")
    slave.close()


FMPY_SCRIPT = """
import json, sys
from fmpy import simulate_fmu
logged = []
try:
    simulate_fmu(sys.argv[1], start_values={"u_cc": 5.0}, stop_time=0.01,
                 logger=lambda env, name, status, category, message: logged.append((status, message.decode())))
    raised = None
except Exception as err:
    raised = str(err)
print(json.dumps({"raised": raised, "logged": logged}))
"""


def test_fmpy_simulate_fmu_fails_naming_the_value_and_the_range(fmu_dir, tmp_path):
    """Before: the run went on with u_cc = 5 (co-contraction beyond full)."""
    proc = subprocess.run([sys.executable, "-c", FMPY_SCRIPT, str(fmu_dir / "DriverNMS.fmu")], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["raised"] and "fmi2ExitInitializationMode failed" in out["raised"]
    assert [3, MESSAGE] in out["logged"]                         # logged as fmi2Error


@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")
def test_a_c_host_gets_an_error_from_exit_initialization_with_the_message(fmu_dir, tmp_path):
    exe = tmp_path / "host"
    subprocess.run(["gcc", "-O1", "-Wall", f"-I{build_fmus._fmi2_headers()}", "-o", str(exe), str(HOST_SOURCE),
                    "-ldl", "-lm", "-lpthread"], check=True, capture_output=True)
    path = fmu_dir / "DriverNMS.fmu"
    md = fmpy.read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipped = fmpy.extract(str(path), unzipdir=str(tmp_path / "DriverNMS"))
    argv = [str(exe), "10", "0.001", "plain", unzipped, "DriverNMS", md.guid, str(vr["T_hand"]), str(vr["sw_angle"]),
            "0.1"]
    proc = subprocess.run(argv, env={"PATH": "/usr/bin:/bin", "HOST_START": f"DriverNMS:{vr['u_cc']}=5"},
                          cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 1 and proc.stdout == "", proc.stderr[-2000:]
    assert f"[DriverNMS 3 logStatusError] {MESSAGE}" in proc.stderr.splitlines()
    # pythonfmu returns fmi2Fatal for the Python exception that refuses the value (interpretation
    # H4); the message itself is logged as fmi2Error
    assert re.search(r"DriverNMS: fmi2ExitInitializationMode returned [34]\b", proc.stderr), proc.stderr


@pytest.fixture(scope="module")
def ssp_u_cc_5(fmu_dir, tmp_path_factory):
    """cosim export dlc_80 --set driver.u_cc=0.5, its binding then edited to 5 (as a user might)."""
    out = tmp_path_factory.mktemp("bounds_ssp")
    exported, edited = out / "dlc.ssp", out / "dlc_u_cc_5.ssp"
    assert main(["export", "dlc_80", "--ssp", str(exported), "--fmus", str(fmu_dir), "--set", "driver.u_cc=0.5",
                 "--set", "scenario.duration=0.1"]) == 0
    with zipfile.ZipFile(exported) as src, zipfile.ZipFile(edited, "w", zipfile.ZIP_DEFLATED) as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "SystemStructure.ssd":
                data, n = re.subn(rb'(<ssv:Parameter name="u_cc">\s*<ssv:Real value=")0\.5"', rb'\g<1>5"', data)
                assert n == 1
            dst.writestr(item, data)
    return edited


def test_cosim_simulate_of_an_ssp_with_u_cc_5_fails_with_the_message(ssp_u_cc_5, tmp_path, capsys):
    capsys.readouterr()
    code = main(["simulate", str(ssp_u_cc_5), "--out", str(tmp_path / "out")])
    captured = capsys.readouterr()
    assert code == 4
    assert json.loads(captured.out)["status"] == "failed"
    assert f"cosim: failed: t = 0.0000 s: driver: {MESSAGE} " in captured.err


LIBCOSIM_RUN = """
import sys
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import log_output_level, CosimLogLevel
log_output_level(CosimLogLevel.ERROR)
ex = CosimExecution.from_ssp_file(ssp_path=sys.argv[1], step_size=int(1e6))
print("simulated" if ex.simulate_until(target_time=int(1e7)) else "refused")
"""


def test_libcosim_refuses_the_ssp_with_the_message(ssp_u_cc_5, tmp_path):
    """libcosim logs the FMU's message (on stdout) and ends: the model error it throws on its
    worker thread aborts the process."""
    pytest.importorskip("libcosimpy")
    proc = subprocess.run([sys.executable, "-c", LIBCOSIM_RUN, str(ssp_u_cc_5)], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)
    assert "simulated" not in proc.stdout and proc.returncode != 0
    assert f"[FMI status=error, category=logStatusError] {MESSAGE}" in proc.stdout, proc.stdout[-2000:]
    assert "Model error" in proc.stderr, proc.stderr[-2000:]
