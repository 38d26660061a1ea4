"""The three FMUs: fmpy validation, standalone runs, self-contained bundles (interpretation H4)."""
import zipfile

import fmpy
import pytest
from fmpy.validation import validate_fmu

import build_fmus
from cosim.nms.system.wiring import MODEL_OF, SIGNAL_SOURCE
from cosim.resources import FMU_PACKAGE_PREFIX

MODELS = tuple(MODEL_OF.values())
BUILT = (*MODELS, SIGNAL_SOURCE)      # and the source of an [[input]] in an SSP


def test_the_build_makes_exactly_the_fmus_the_wiring_connects_and_the_signal_source(fmu_dir):
    assert set(build_fmus.WRAPPERS) == set(BUILT)
    assert sorted(p.stem for p in fmu_dir.glob("*.fmu")) == sorted(BUILT)


@pytest.mark.parametrize("model", BUILT)
def test_fmu_passes_fmpy_validation(fmu_dir, model):
    assert validate_fmu(str(fmu_dir / f"{model}.fmu")) == []


@pytest.mark.parametrize("model", BUILT)
def test_fmu_runs_standalone_with_default_inputs(fmu_dir, model, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)                      # runs from any directory
    result = fmpy.simulate_fmu(str(fmu_dir / f"{model}.fmu"), stop_time=0.5, output_interval=1e-3)
    assert result["time"][-1] == pytest.approx(0.5)
    if model == "VehicleBicycle":
        assert result["X"][-1] == pytest.approx(0.5 * 80 / 3.6, rel=1e-9)


def test_ports_are_exactly_the_spec_contract(fmu_dir):
    spec = {
        "DriverNMS": ({"sw_angle", "sw_rate", "veh_X", "veh_Y", "veh_psi", "veh_vy", "veh_yaw_rate"},
                      {"T_hand", "sw_angle_desired", "T_brain", "T_muscle", "T_intrinsic", "T_reflex",
                       "T_correction", "T_cocontraction", "arm_angle"}),
        "SteeringSystem": ({"T_hand", "Fy_front", "F_rack_dist"},
                           {"sw_angle", "sw_rate", "delta_front", "x_rack", "T_column", "T_assist", "F_rack"}),
        "VehicleBicycle": ({"delta_front", "F_dist_front"},
                           {"Fy_front", "alpha_front", "X", "Y", "psi", "yaw_rate", "vy", "ay"}),
    }
    for model, (inputs, outputs) in spec.items():
        md = fmpy.read_model_description(str(fmu_dir / f"{model}.fmu"))
        ins = {v.name for v in md.modelVariables if v.causality == "input"}
        outs = {v.name for v in md.modelVariables if v.causality == "output"}
        assert inputs <= ins and outputs <= outs
        assert all(v.type == "Real" for v in md.modelVariables if v.name in inputs | outputs)


def test_parameters_carry_table_values_units_and_descriptions(fmu_dir):
    md = fmpy.read_model_description(str(fmu_dir / "DriverNMS.fmu"))
    v = {x.name: x for x in md.modelVariables}
    assert float(v["K_cont"].start) == 636.86 and v["K_cont"].unit == "N.m/rad"
    assert float(v["T_prev"].start) == 0.2 and "Table" in v["K_cont"].description
    md = fmpy.read_model_description(str(fmu_dir / "SteeringSystem.fmu"))
    v = {x.name: x for x in md.modelVariables}
    assert float(v["r_swr"].start) == pytest.approx(104.72, abs=0.01)


def test_each_build_bundles_its_core_under_a_build_unique_name(fmu_dir):
    """interpretation H4: all pythonfmu FMUs share one interpreter; a hashed package name keeps FMUs
    from different builds from importing each other's physics."""
    names = set()
    for model in MODELS:
        with zipfile.ZipFile(fmu_dir / f"{model}.fmu") as z:
            pkgs = {n.split("/")[1] for n in z.namelist() if n.startswith(f"resources/{FMU_PACKAGE_PREFIX}")}
        assert len(pkgs) == 1
        names |= pkgs
    assert len(names) == 1                             # one build: one shared, identical core


def test_fmus_in_a_run_execute_their_packed_code(run_scenario):
    """The build imports the wrappers to write the model description; those imports must not
    leak, or in-process runs (like these tests) would exercise the build's code, not the FMU's."""
    import sys
    run_scenario("ff_step")
    bundled = [m for name, m in sys.modules.items() if name.startswith(FMU_PACKAGE_PREFIX) and getattr(m, "__file__", None)]
    assert bundled
    assert all("/resources/" in m.__file__ for m in bundled)
