"""Every scenario exports to SSP: each [[input]] as a SignalSource component (its shape, fields,
gain and calibrated amplitude as bindings), and the export, run by cosim simulate, FMPy's SSP
runner and libcosim, computes what cosim run computes, with inputs of every kind."""
import json
import subprocess
import sys
import zipfile

import numpy as np
import pytest
from lxml import etree

from cosim import resources
from cosim.cli import main
from cosim.master import TimeSeries
from cosim.master.ssp import read_ssp
from cosim.master.ssp.common import SSD_NAME, validate
from cosim.nms import scenarios as scenario
from cosim.nms.system import build as nms_build
from cosim.nms.system.calibrate import calibrate
from cosim.nms.system.ssp_export import export
from cosim.runner import ssp_run
from nms_models.signals import SOURCE, source_fields

from tests.nms.system.test_ssp_export import FMPY_SCRIPT

H = 1e-3
SOURCE_DEFAULTS = {name: p.value for name, p in SOURCE.items()}
HEAD = """[scenario]
name = "{name}"
thesis = "test"
description = "inputs of every kind"
duration = 2.0

[driver]
desired_source = "input"
enable_correction = false
"""
# a sweep, a front-axle force on both paths (two sources), a table, a sine with an end, a constant
# (not 0 at t = 0: FMPy's runner feeds 0.0 into every first step, docs/importing.md FMPy point 6)
INPUTS = {
    "sweep_both": """
[[input]]
target = "driver.sw_angle_command"
shape = "sweep"
start = 0.2
stop = 1.9
f_start = 0.5
f_stop = 3.0
amplitude = 0.1
taper = 0.3

[[input]]
target = "front_axle_force"
path = "both"
shape = "pulse"
start = 0.5
duration = 0.6
edge = 0.1
amplitude = 3000.0
""",
    "table_sine": """
[[input]]
target = "driver.sw_angle_command"
shape = "table"
time = [0.0, 0.5, 1.5, 2.0]
value = [0.0, 0.0, 0.3, 0.3]

[[input]]
target = "steering.F_rack_dist"
shape = "sine"
start = 0.3
stop = 1.7
frequency = 3.0
amplitude = 150.0
""",
    "constant": """
[[input]]
target = "vehicle.F_dist_front"
shape = "constant"
amplitude = 200.0
""",
}


@pytest.fixture(scope="module")
def kinds(tmp_path_factory):
    folder = tmp_path_factory.mktemp("kinds")
    for name, inputs in INPUTS.items():
        (folder / f"{name}.toml").write_text(HEAD.format(name=name) + inputs)
    return folder


def load(name_or_file, sets=()):
    return scenario.Scenario.load(str(name_or_file), list(sets), output_interval=H)


def cosim_run_every_step(sc, fmu_dir) -> dict:
    """What cosim run computes (run.run: the calibration, then build.prepare), every step, full precision."""
    for i, spec in enumerate(sc.experiment.inputs):
        if "calibrate" in spec:
            calibrate(sc, i, fmu_dir)
    series = TimeSeries()
    execution, _, _ = nms_build.prepare(sc, fmu_dir, observers=[series])
    assert execution.run(until=sc.experiment.duration).status == "ok"
    return series.table()


def simulate_every_step(ssp, tmp_path) -> dict:
    """cosim simulate of the SSP (runner/ssp_run.simulate), every step, full precision."""
    series = TimeSeries()
    assert ssp_run.simulate(ssp, tmp_path / "sim", output_interval=H, observers=[series]).status.value == "ok"
    return series.table()


def max_difference(ours: dict, theirs: dict) -> float:
    assert len(ours["time"]) == len(theirs["time"])
    return max(float(np.max(np.abs(ours[c] - theirs[c]))) for c in ours)


CASES = [("kinds", "sweep_both"), ("kinds", "table_sine"), ("kinds", "constant"), ("shipped", "lane_keeping_20"),
         ("shipped", "lissajous_80"), ("shipped", "rack_force")]


@pytest.mark.parametrize("where, name", CASES)
def test_cosim_simulate_of_the_export_is_cosim_run_bit_for_bit(where, name, kinds, fmu_dir, tmp_path):
    file = kinds / f"{name}.toml" if where == "kinds" else name
    sets = [] if where == "kinds" else ["scenario.duration=2"]
    info = export(load(file, sets), tmp_path / "x.ssp", fmu_dir)
    ours = cosim_run_every_step(load(file, sets), fmu_dir)
    assert max_difference(ours, simulate_every_step(tmp_path / "x.ssp", tmp_path)) == 0.0
    assert info["signal_sources"] == {"sweep_both": ["input0", "input1_steering", "input1_vehicle"],
                                      "table_sine": ["input0", "input1"]}.get(name, ["input0"])
    inputs = [c for c in ours if c in ("steering.F_rack", "driver.sw_angle_desired", "vehicle.vy")]
    assert inputs and max(float(np.max(np.abs(ours[c]))) for c in inputs) > 0.01     # the inputs acted


def test_a_calibrated_amplitude_travels_as_the_sources_binding(fmu_dir, tmp_path):
    """step_steer_80: the amplitude for 4 m/s2 of steady ay is found at export, as cosim run finds it."""
    sets = ["scenario.duration=3"]
    info = export(load("step_steer_80", sets), tmp_path / "x.ssp", fmu_dir)
    run_sc = load("step_steer_80", sets)
    ours = cosim_run_every_step(run_sc, fmu_dir)
    found = run_sc.experiment.inputs[0]["fields"]["amplitude"]
    assert info["calibration"][0]["amplitude"] == found != 0.4          # 0.4 rad: the file's first guess
    bound = read_ssp(tmp_path / "x.ssp").system.instances["input0"].start_values
    assert bound["amplitude"] == found and bound["shape_enum"] == 1     # smooth_step, by its twin too
    assert max_difference(ours, simulate_every_step(tmp_path / "x.ssp", tmp_path)) == 0.0


def test_every_scenario_of_cosim_list_exports_its_inputs_as_sources(fmu_dir, tmp_path, monkeypatch):
    """All of cosim list (the calibration runs stubbed: the test above runs one), each SSD valid."""
    monkeypatch.setattr("cosim.nms.system.ssp_export.calibrate", lambda sc, i, fmu_dir: {"input": i})
    names = [name for name, _, _ in scenario.list_scenarios()[0]]
    assert sorted(names) == sorted(path.stem for path in resources.SCENARIOS.glob("*.toml"))   # every one shipped
    for name in names:
        sc = load(name)
        assert main(["export", name, "--ssp", str(tmp_path / f"{name}.ssp"), "--fmus", str(fmu_dir)]) == 0
        with zipfile.ZipFile(tmp_path / f"{name}.ssp") as zf:
            assert validate(etree.fromstring(zf.read(SSD_NAME))) == []
        system = read_ssp(tmp_path / f"{name}.ssp").system
        sources = {n: i for n, i in system.instances.items() if n.startswith("input")}
        assert len(sources) == len(sc.experiment.inputs)          # one route each in the shipped scenarios
        for i, spec in enumerate(sc.experiment.inputs):
            values = sources[f"input{i}"].start_values
            assert values["shape"] == spec["shape"]
            fields = source_fields(spec["shape"], {**SOURCE_DEFAULTS, **values})
            assert {k: v for k, v in fields.items() if k in spec["fields"]} == spec["fields"], name


@pytest.mark.parametrize("name", ["sweep_both", "table_sine"])
def test_fmpys_ssp_runner_on_an_export_with_inputs_computes_what_cosim_run_computes(name, kinds, fmu_dir, tmp_path):
    export(load(kinds / f"{name}.toml"), tmp_path / "x.ssp", fmu_dir)
    done = subprocess.run([sys.executable, "-c", FMPY_SCRIPT, str(tmp_path / "x.ssp"), "2.0", repr(H),
                           str(tmp_path / "fmpy.npy"), "recipe"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0 and json.loads(done.stdout.strip().splitlines()[-1])["ok"], done.stderr[-2000:]
    fmpy = np.load(tmp_path / "fmpy.npy")
    ours = cosim_run_every_step(load(kinds / f"{name}.toml"), fmu_dir)
    # FMPy's row k holds the values after the step to t_k+1 (docs/importing.md, FMPy point 7)
    columns = [c for c in fmpy.dtype.names[1:] if c in ours]
    assert len(columns) == len(ours) - 1
    worst = max(float(np.max(np.abs(fmpy[c][:2000] - ours[c][1:]))) for c in columns)
    assert worst == 0.0


@pytest.mark.parametrize("name", ["sweep_both", "constant"])
def test_libcosim_on_an_export_with_inputs_computes_what_cosim_run_computes(name, kinds, fmu_dir, tmp_path):
    """The constant too: libcosim exchanges the sources' outputs at t = 0 (FMPy's runner does not)."""
    pytest.importorskip("libcosimpy")
    from tests.fmu.test_libcosim import LIBCOSIM_RUN
    export(load(kinds / f"{name}.toml"), tmp_path / "x.ssp", fmu_dir)
    proc = subprocess.run([sys.executable, "-c", LIBCOSIM_RUN, str(tmp_path / "x.ssp"), "2"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    theirs = json.loads(proc.stdout.strip().splitlines()[-1])
    ours = cosim_run_every_step(load(kinds / f"{name}.toml"), fmu_dir)
    assert {c for c in ours if c != "time"} <= set(theirs)
    # libcosim's steps are t_k+1 - t_k from nanoseconds (1e-16 s of jitter); the sources keep to
    # the grid of its first step (nms_models.signals.communication_time): measured 0.0
    assert {c: theirs[c] - ours[c][-1] for c in ours if c != "time" and theirs[c] != ours[c][-1]} == {}


@pytest.mark.parametrize("inputs, fragments", [
    ("[[input]]\ntarget = \"driver.sw_angle_command\"\nshape = \"table\"\ntime = [{times}]\nvalue = [{values}]\n",
     ["input[0].time", "a table of 33 points is longer than the 32 a SignalSource carries", "fix: give the table at"]),
    ("[[input]]\ntarget = \"vehicle.F_dist_front\"\nshape = \"constant\"\namplitude = 1.0\n\n"
     "[[input]]\ntarget = \"front_axle_force\"\npath = \"both\"\nshape = \"constant\"\namplitude = 2.0\n",
     ["input[1].target", "vehicle.F_dist_front is driven already", "an SSP connects one source to an input"]),
])
def test_an_input_an_ssp_cannot_carry_is_refused_in_one_line(inputs, fragments, fmu_dir, tmp_path, capsys):
    text = inputs.format(times=", ".join(f"{t}.0" for t in range(33)), values=", ".join(["0.0"] * 33))
    (tmp_path / "x.toml").write_text(HEAD.format(name="x") + text)
    code = main(["export", str(tmp_path / "x.toml"), "--ssp", str(tmp_path / "x.ssp"), "--fmus", str(fmu_dir)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "Traceback" not in err[0], err
    assert all(f in err[0] for f in fragments) and "x.toml" in err[0], err[0]
    assert not (tmp_path / "x.ssp").exists()
