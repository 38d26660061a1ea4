"""What any importer relies on: the FMU state, the communication step, the Enumeration twins of
the String choices and the default experiment, each FMU on its own (docs/importing.md)."""
import math

import fmpy
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from cosim.master import Slave
from cosim.nms.system.wiring import MODEL_OF

MODELS = tuple(MODEL_OF.values())
# a Real input each FMU gets as A sin(2 pi t), and the outputs compared
DRIVEN = {"DriverNMS": ("sw_angle", 0.1), "SteeringSystem": ("T_hand", 2.0), "VehicleBicycle": ("delta_front", 0.01)}


def started(fmu_dir, model, start_values=None, name="x"):
    slave = Slave(name, fmu_dir / f"{model}.fmu")
    slave.instantiate()
    slave.initialize(start_values or {}, "test")
    return slave


def advance(slave, model, t, steps):
    """Step with the driven input; returns (time, every Real output after each step)."""
    port, amplitude = DRIVEN[model]
    vr_in = [slave.variables[port].valueReference]
    outs = [slave.variables[n].valueReference for n in slave.model.outputs()]
    rows = []
    for h in steps:
        slave.fmu.setReal(vr_in, [amplitude * math.sin(2 * math.pi * t)])
        slave.fmu.doStep(t, h)
        t += h
        rows.append(slave.fmu.getReal(outs))
    return t, np.array(rows)


def test_model_descriptions_declare_state_variable_steps_and_the_default_experiment(fmu_dir):
    for model in MODELS:
        md = fmpy.read_model_description(str(fmu_dir / f"{model}.fmu"))
        cs = md.coSimulation
        assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate and cs.canHandleVariableCommunicationStepSize
        ex = md.defaultExperiment
        assert (float(ex.startTime), float(ex.stopTime), float(ex.stepSize)) == (0.0, 1.0, 1e-3)


@pytest.mark.parametrize("model", MODELS)
def test_every_declared_real_start_is_the_value_the_fmu_starts_with(fmu_dir, model):
    """pythonfmu writes 16 significant digits; a double needs 17: r_swr was declared 1 ulp off its
    value, so a host that sets the declared start values ran another car than the FMU's defaults."""
    slave = Slave("x", fmu_dir / f"{model}.fmu")
    declared = {v.name: float(v.start) for v in slave.md.modelVariables if v.type == "Real" and v.start is not None}
    slave.instantiate()
    got = slave.fmu.getReal([slave.variables[n].valueReference for n in declared])
    assert dict(zip(declared, got)) == declared
    assert model != "SteeringSystem" or "r_swr" in declared
    slave.close()


def test_fmpy_without_arguments_runs_the_default_experiment(fmu_dir, tmp_path, monkeypatch):
    """FMPy's CLI without arguments runs the DefaultExperiment, 1 s at 1 ms; a step FMPy picks
    itself (70 ms for DriverNMS alone) would give sw_angle 3.1e9 rad with status OK."""
    monkeypatch.chdir(tmp_path)
    for model in MODELS:
        result = fmpy.simulate_fmu(str(fmu_dir / f"{model}.fmu"))
        assert result["time"][-1] == pytest.approx(1.0)
        assert np.diff(result["time"]).max() == pytest.approx(1e-3)
    assert result["X"][-1] == pytest.approx(1.0 * 80 / 3.6, rel=1e-12)


@pytest.mark.parametrize("model", MODELS)
def test_state_restore_and_deserialise_continue_bit_identically(fmu_dir, model):
    """A restore sets the whole instance, not only the declared variables (with those alone,
    VehicleBicycle's Y after 500 more steps comes out 2.127 m where the first pass gives 1.042 m)."""
    slave = started(fmu_dir, model)
    t_half, _ = advance(slave, model, 0.0, [1e-3] * 700)
    state = slave.fmu.getFMUstate()
    data = slave.fmu.serializeFMUstate(state)
    _, first = advance(slave, model, t_half, [1e-3] * 500)
    slave.fmu.setFMUstate(state)
    slave.fmu.freeFMUstate(state)
    _, second = advance(slave, model, t_half, [1e-3] * 500)
    fresh = started(fmu_dir, model, name="fresh")
    restored = fresh.fmu.deSerializeFMUstate(data)
    fresh.fmu.setFMUstate(restored)
    fresh.fmu.freeFMUstate(restored)
    _, third = advance(fresh, model, t_half, [1e-3] * 500)
    slave.close()
    fresh.close()
    assert np.abs(first).max() > 0
    assert first.tobytes() == second.tobytes() == third.tobytes()


@pytest.mark.parametrize("model", MODELS)
def test_a_changed_step_continues_as_a_new_discretisation(fmu_dir, model):
    """Each step is taken with its own length (integrated with the first one, X would be 16.67 m
    where 22.22 m is right): outputs at common times agree with the fixed-step run to the
    integration error (preview_angle is the input sample at the step's start, 1 or 2 ms back:
    not compared)."""
    steps = [1e-3] * 200 + [2e-3] * 200 + [0.5e-3] * 400      # 0.2 s, 0.4 s, 0.2 s
    fixed, varied = started(fmu_dir, model), started(fmu_dir, model, name="varied")
    t1, a = advance(fixed, model, 0.0, [1e-3] * 800)
    t2, b = advance(varied, model, 0.0, steps)
    names = fixed.model.outputs()
    fixed.close()
    varied.close()
    assert t1 == pytest.approx(0.8) and t2 == pytest.approx(0.8)
    common = np.r_[np.arange(200), 200 + 2 * np.arange(200) + 1, 600 + np.arange(200)]   # 1 ms rows
    at = np.r_[np.arange(200), 200 + np.arange(200), 400 + 2 * np.arange(200) + 1]       # their rows in b
    scale = np.maximum(np.abs(a).max(axis=0), 1e-12)
    error = dict(zip(names, np.abs(a[common] - b[at]).max(axis=0) / scale))
    error.pop("preview_angle", None)
    assert max(error.values()) < 5e-3, error          # measured at most 3.3e-3 (T_correction)


def test_a_changed_step_keeps_the_straight_run_exact(fmu_dir):
    """X = vx t for a car going straight, whatever the steps."""
    slave = started(fmu_dir, "VehicleBicycle")
    t = 0.0
    for h in [1e-3] * 200 + [2e-3] * 200 + [0.5e-3] * 400 + [3e-3] * 100:
        slave.fmu.doStep(t, h)
        t += h
    X = slave.fmu.getReal([slave.variables["X"].valueReference])[0]
    slave.close()
    assert X == pytest.approx(t * 80 / 3.6, rel=1e-12)


@pytest.mark.parametrize("model", MODELS)
def test_a_step_beyond_the_internal_limit_is_taken_in_substeps(fmu_dir, model):
    """0.07 s, what FMPy's CLI once chose for DriverNMS, was refused; now it is 18 internal
    substeps of 3.9 ms (tests/fmu/test_substeps.py). A step that is not > 0 and finite is still
    refused there."""
    slave = started(fmu_dir, model)
    slave.fmu.doStep(0.0, 0.07)
    slave.fmu.doStep(0.07, 0.07)
    assert not [text for status, text in slave.messages if status >= 2], slave.messages
    slave.close()


def test_a_value_reference_that_is_not_a_real_is_refused_by_get_and_set_real(fmu_dir):
    """A Boolean's value reference in fmi2GetReal was read as 1.0 with status OK; it is refused,
    naming the reference, as pythonfmu refuses it."""
    for access in ("getReal", "setReal"):
        slave = started(fmu_dir, "DriverNMS", name=access)
        vr = slave.variables["enable_reflexes"].valueReference
        with pytest.raises(FMICallException) as err:
            slave.fmu.getReal([vr]) if access == "getReal" else slave.fmu.setReal([vr], [0.0])
        assert err.value.status == 4                      # fmi2Fatal, as pythonfmu's own accessors
        assert f"valueReference {vr} is not a Real variable" in slave.first_error()
        slave.healthy = False      # as the master marks it: after fmi2Fatal no call, not even a free
        slave.close()


def test_a_non_finite_output_is_an_error_that_names_it(fmu_dir):
    slave = started(fmu_dir, "VehicleBicycle")
    slave.fmu.setReal([slave.variables["delta_front"].valueReference], [float("nan")])
    with pytest.raises(FMICallException) as err:
        slave.fmu.doStep(0.0, 1e-3)
    assert err.value.status == 3
    assert "diverged" in slave.first_error() and "output" in slave.first_error()
    slave.close()


def test_enumeration_twin_selects_the_same_model_as_the_string(fmu_dir):
    md = fmpy.read_model_description(str(fmu_dir / "VehicleBicycle.fmu"))
    items = [(i.name, int(i.value)) for i in md.typeDefinitions[0].items]
    assert items == [("by_string", 0), ("linear", 1), ("pacejka", 2)]
    by_string = started(fmu_dir, "VehicleBicycle", {"tyre_model": "pacejka"})
    by_enum = started(fmu_dir, "VehicleBicycle", {"tyre_model_enum": 2}, name="enum")
    linear = started(fmu_dir, "VehicleBicycle", name="linear")
    steps = [1e-3] * 1500
    results = [advance(s, "VehicleBicycle", 0.0, steps)[1] for s in (by_string, by_enum, linear)]
    for s in (by_string, by_enum, linear):
        s.close()
    assert results[0].tobytes() == results[1].tobytes()
    assert not np.array_equal(results[0], results[2])


def test_driver_choices_have_enumeration_twins(fmu_dir):
    md = fmpy.read_model_description(str(fmu_dir / "DriverNMS.fmu"))
    types = {t.name: [i.name for i in t.items] for t in md.typeDefinitions}
    assert types["variant_enum"] == ["by_string", "nms", "original", "preview_only", "angle_servo"]
    assert types["road_enum"] == ["by_string", "iso3888_1", "straight"]
    assert set(types) == {"variant_enum", "visual_delay_enum", "desired_source_enum", "road_enum", "internal_model_enum"}


@pytest.mark.parametrize("start_values, message", [
    ({"tyre_model": "pacejka", "tyre_model_enum": 1}, "disagree"),
    ({"tyre_model_enum": 3}, "not one of 0..2"),
])
def test_contradicting_or_unknown_enumeration_values_are_refused(fmu_dir, start_values, message):
    slave = Slave("x", fmu_dir / "VehicleBicycle.fmu")
    slave.instantiate()
    with pytest.raises(Exception):
        slave.initialize(start_values, "test")
    assert message in " ".join(m for _, m in slave.messages)
    slave.close()


def test_the_reason_of_an_error_reaches_a_host_that_did_not_ask_for_debug_logging(fmu_dir, tmp_path, monkeypatch):
    """pythonfmu passes messages only with debug logging on, so FMPy's simulate_fmu (debug
    logging off) would say 'status 3' and nothing else; the loader always passes errors."""
    monkeypatch.chdir(tmp_path)
    messages = []

    def logger(env, instance, status, category, message):
        messages.append((status, message.decode() if isinstance(message, bytes) else message))
    with pytest.raises(FMICallException):
        fmpy.simulate_fmu(str(fmu_dir / "VehicleBicycle.fmu"), stop_time=1.0, logger=logger,
                          start_values={"delta_front": float("nan")})
    assert any(status == 3 and "output Fy_front = nan" in text for status, text in messages), messages
