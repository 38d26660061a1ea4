"""Any communication step alone: an FMU given a step above its internal limit (MAX_STEP) takes
n = ceil(h / MAX_STEP) internal substeps of h / n, each input on the line through its last two
communication-point samples; steps at or below the limit are taken as before; the coupled
system's stable limit stays with cosim run and cosim simulate (docs/numerics.md, "One FMU alone
and the coupled system")."""
import math
import zipfile

import fmpy
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from cosim.cli import main
from cosim.master import Slave
from cosim.master.ssp import read_ssp
from nms_models.driver import DriverStepper, driver_from_parameters
from nms_models.lti import MAX_STEP
from nms_models.steering import OUTPUTS as STEERING_OUTPUTS, SteeringStepper, steering_from_parameters
from nms_models.vehicle import BicycleVehicle, VehicleStepper

MODELS = ("DriverNMS", "SteeringSystem", "VehicleBicycle")
VX = 80 / 3.6


def started(fmu_dir, model, start_values=None, name="x"):
    slave = Slave(name, fmu_dir / f"{model}.fmu")
    slave.instantiate()
    slave.initialize(start_values or {}, "test")
    return slave


# inputs as functions of time, sampled at each communication point (the vehicle's pose for the
# driver: a weave at VX; the wheel angle and its rate)
def steering_inputs(t):
    return {"T_hand": 2.0 * math.sin(2 * math.pi * t), "Fy_front": 3000.0 * math.sin(2 * math.pi * 1.3 * t + 0.4),
            "F_rack_dist": 100.0 * math.cos(2 * math.pi * 0.7 * t)}


def vehicle_inputs(t):
    return {"delta_front": 0.01 * math.sin(2 * math.pi * t), "F_dist_front": 500.0 * math.sin(2 * math.pi * 0.7 * t)}


def driver_inputs(t):
    w = 2 * math.pi * 0.5
    return {"sw_angle": 0.02 * math.sin(w * t + 0.3), "sw_rate": 0.02 * w * math.cos(w * t + 0.3),
            "veh_X": VX * t, "veh_Y": 0.3 * math.sin(w * t), "veh_psi": 0.3 * w / VX * math.cos(w * t),
            "veh_vy": 0.0, "veh_yaw_rate": -0.3 * w * w / VX * math.sin(w * t), "sw_angle_command": 0.0}


INPUTS = {"DriverNMS": driver_inputs, "SteeringSystem": steering_inputs, "VehicleBicycle": vehicle_inputs}


def times(steps):
    """The communication points t_k as drive() computes them (t += h: the inputs of the
    references must be sampled at the same floats, the desired path amplifies 1e-16 to 1e-9)."""
    t, out = 0.0, []
    for h in steps:
        out.append(t)
        t += h
    return out


def drive(slave, model, steps, inputs=None):
    """Step with the inputs sampled at each communication point; every Real output after each step."""
    inputs = inputs or INPUTS[model]
    names = list(inputs(0.0))
    vr_in = [slave.variables[n].valueReference for n in names]
    vr_out = [slave.variables[n].valueReference for n in slave.model.outputs()]
    t, rows = 0.0, []
    for h in steps:
        u = inputs(t)
        slave.fmu.setReal(vr_in, [u[n] for n in names])
        slave.fmu.doStep(t, h)
        t += h
        rows.append(slave.fmu.getReal(vr_out))
    return dict(zip(slave.model.outputs(), np.array(rows).T))


def stepper_outputs(model, stepper, values):
    """One step of an nms_models stepper with the FMU's inputs (a dict); its outputs by FMU name."""
    if model == "SteeringSystem":
        return dict(zip(STEERING_OUTPUTS, stepper.step(values["T_hand"], values["Fy_front"], values["F_rack_dist"])))
    if model == "VehicleBicycle":
        y = stepper.step(values["delta_front"], values["F_dist_front"])
        return dict(zip(("Fy_front", "alpha_front", "ay", "vy", "yaw_rate", "X", "Y", "psi"), (*y, *stepper.x)))
    return dict(stepper.step(0.0, *values.values()))


def new_stepper(model, h, values=None):
    if model == "SteeringSystem":
        return SteeringStepper(steering_from_parameters(values or {}), h)
    if model == "VehicleBicycle":
        return VehicleStepper(BicycleVehicle.from_parameters(values or {}), h)
    return DriverStepper(driver_from_parameters(values or {}), h)


def worst(got: dict, ref: dict) -> float:
    """Largest difference of any output relative to its peak (floored at 1e-3 of the unit)."""
    return max(float(np.max(np.abs(got[k] - ref[k])) / max(1e-3, np.max(np.abs(ref[k])))) for k in ref)


# -- FMPy's defaults and the straight run ------------------------------------------------------
@pytest.mark.parametrize("model", MODELS)
def test_fmpys_defaults_run_each_fmu_alone(fmu_dir, model, tmp_path, monkeypatch):
    """simulate_fmu(stop_time=5): FMPy communicates at its output interval, the DefaultExperiment's
    1 ms doubled until at most 1000 points remain: 8 ms, which the FMU refused before."""
    monkeypatch.chdir(tmp_path)
    result = fmpy.simulate_fmu(str(fmu_dir / f"{model}.fmu"), stop_time=5.0)
    assert result["time"][-1] == pytest.approx(5.0)
    assert np.diff(result["time"]).max() == pytest.approx(8e-3)
    assert all(np.isfinite(result[name]).all() for name in result.dtype.names)


@pytest.mark.parametrize("h", [0.01, 0.05])
def test_a_straight_run_at_long_steps_reaches_vx_t(fmu_dir, h, tmp_path, monkeypatch):
    """X = 22.22 m/s * 5 s = 111.1 m at 10 ms (3 substeps of 3.33 ms) and 50 ms (13 of 3.85 ms)."""
    monkeypatch.chdir(tmp_path)
    result = fmpy.simulate_fmu(str(fmu_dir / "VehicleBicycle.fmu"), stop_time=5.0, step_size=h, output_interval=h,
                               start_values={"vx": 22.22})
    assert result["time"][-1] == pytest.approx(5.0)
    assert result["X"][-1] == pytest.approx(111.1, rel=1e-12)          # measured 2e-14 at 50 ms
    assert np.abs(result["Y"]).max() == 0.0 and np.abs(result["psi"]).max() == 0.0


def test_long_short_and_jittered_steps_keep_the_straight_run_exact(fmu_dir):
    """X = vx t whatever the steps, long ones and those computed from times among them."""
    slave = started(fmu_dir, "VehicleBicycle")
    t = 0.0
    for h in [1e-3] * 20 + [10e-3] * 20 + [2e-3] * 20 + [8e-3 * (1 + 1e-13), 8e-3 * (1 - 1e-13)] * 10 + [0.05] * 4:
        slave.fmu.doStep(t, h)
        t += h
    X = slave.fmu.getReal([slave.variables["X"].valueReference])[0]
    slave.close()
    assert X == pytest.approx(t * VX, rel=1e-12)


# -- what the substeps compute -------------------------------------------------------------------
@pytest.mark.parametrize("model, H", [("SteeringSystem", 8e-3), ("SteeringSystem", 10e-3),
                                      ("VehicleBicycle", 8e-3), ("VehicleBicycle", 12e-3)])
def test_substeps_of_a_linear_block_are_its_exact_step_over_the_whole_step(fmu_dir, model, H):
    """The steering system and the linear-tyre vehicle step exactly for a ramp input at any h
    (lti.RampHoldDiscretisation; the vehicle's X, Y by Simpson on nodes 0.5 ms apart at 8 and
    12 ms either way): n substeps with the inputs on the line through the last two communication
    points must give their stepper's one step of H with the same samples, to rounding. A
    substep 0 that extrapolated from the previous substep's sample (slope n s_k - (n-1) s_k-1)
    would not."""
    steps = int(round(0.6 / H))
    slave = started(fmu_dir, model)
    got = drive(slave, model, [H] * steps)
    slave.close()
    stepper = new_stepper(model, H)                 # the exact step of H, beyond what the FMU allows one step
    rows = [stepper_outputs(model, stepper, INPUTS[model](t)) for t in times([H] * steps)]
    ref = {k: np.array([r[k] for r in rows]) for k in rows[0]}
    assert worst(got, ref) < 1e-10, worst(got, ref)  # measured at most 4e-14


@pytest.mark.parametrize("visual_delay", ["erlang", "smith", "transport"])
def test_the_driver_in_substeps_is_its_stepper_at_the_substep_with_the_inputs_on_the_line(fmu_dir, visual_delay):
    """The driver (preview, delays, limiter: not linear) at 8 ms against its stepper at 4 ms fed
    what the substeps are to feed it: in substep j of step k every input on the line
    u_k + (u_k - u_k-1) / H * j h (slope 0 in the first step), and at each communication point the
    samples the stepper extrapolates from (preview output, wheel angle and rate, the Smith
    predictor's pose) those of t_k."""
    H, n, steps = 8e-3, 2, 75
    slave = started(fmu_dir, "DriverNMS", {"visual_delay": visual_delay})
    got = drive(slave, "DriverNMS", [H] * steps)
    slave.close()
    h = H / n
    stepper, prev, rows = new_stepper("DriverNMS", h, {"visual_delay": visual_delay}), None, []
    samples = ("prev_p", "prev_sw") + (("prev_pose",) if visual_delay == "smith" else ())
    for t in times([H] * steps):
        u = driver_inputs(t)
        slope = dict.fromkeys(u, 0.0) if prev is None else {x: (u[x] - prev[x]) / H for x in u}
        for j in range(n):
            out = stepper_outputs("DriverNMS", stepper, {x: u[x] + slope[x] * (j * h) for x in u})
            if j == 0:
                kept = {name: getattr(stepper, name) for name in samples}
        stepper.__dict__.update(kept)
        stepper.h_last = H
        rows.append(out)
        prev = u
    ref = {k: np.array([r[k] for r in rows]) for k in rows[0]}
    assert np.abs(ref["T_hand"]).max() > 0.1
    assert worst(got, ref) < 1e-12, worst(got, ref)   # measured 0.0


@pytest.mark.parametrize("model", MODELS)
def test_with_constant_inputs_a_step_of_2h_is_the_fmu_stepped_at_h(fmu_dir, model):
    """Inputs that do not change: the FMU at 8 ms gives, bit for bit, what it gives at 4 ms at the
    same times (the same stepper calls)."""
    values = {name: value for name, value in INPUTS[model](0.15).items()}
    long, short = started(fmu_dir, model), started(fmu_dir, model, name="short")
    a = drive(long, model, [8e-3] * 50, lambda t: values)
    b = drive(short, model, [4e-3] * 100, lambda t: values)
    long.close()
    short.close()
    assert max(np.abs(b[k]).max() for k in b) > 0
    assert all(a[k].tobytes() == b[k][1::2].tobytes() for k in a)


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("h", [1e-3, MAX_STEP])
def test_a_step_at_or_below_the_limit_is_the_stepper_as_before(fmu_dir, model, h):
    """Steps at or below MAX_STEP are one call of the stepper as they were: bit-identical to
    the nms_models stepper fed the same samples."""
    slave = started(fmu_dir, model)
    got = drive(slave, model, [h] * 150)
    slave.close()
    stepper = new_stepper(model, h)
    rows = [stepper_outputs(model, stepper, INPUTS[model](t)) for t in times([h] * 150)]
    assert all(got[k].tobytes() == np.array([r[k] for r in rows]).tobytes() for k in rows[0])


@pytest.mark.parametrize("model", MODELS)
def test_a_state_restored_between_long_steps_continues_bit_identically(fmu_dir, model):
    slave = started(fmu_dir, model)
    drive(slave, model, [10e-3] * 20)
    state = slave.fmu.getFMUstate()
    first = drive(slave, model, [10e-3] * 20)
    slave.fmu.setFMUstate(state)
    slave.fmu.freeFMUstate(state)
    second = drive(slave, model, [10e-3] * 20)
    slave.close()
    assert all(first[k].tobytes() == second[k].tobytes() for k in first)


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("step", [0.0, -1e-3, float("nan"), float("inf")])
def test_a_step_that_is_not_positive_and_finite_is_an_error_that_names_it(fmu_dir, model, step):
    slave = started(fmu_dir, model)
    with pytest.raises(FMICallException) as err:
        slave.fmu.doStep(0.0, step)
    assert err.value.status == 3                     # fmi2Error, never OK
    assert f"communication step {step!r} s is not a positive finite number" in slave.first_error()
    slave.close()


# -- the coupled system's limit ------------------------------------------------------------------
def test_cosim_run_still_refuses_a_step_above_the_coupled_limit(capsys, tmp_path, fmu_dir):
    code = main(["run", "dlc_80", "--step", "0.005", "--out", str(tmp_path / "o"), "--fmus", str(fmu_dir)])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert "--step" in err and "largest stable step 0.004 s" in err and "fix:" in err
    assert not (tmp_path / "o").exists()


def test_cosim_simulate_refuses_a_step_above_the_limit_the_export_carries(capsys, tmp_path, fmu_dir):
    ssp = tmp_path / "dlc_80.ssp"
    assert main(["export", "dlc_80", "--ssp", str(ssp), "--fmus", str(fmu_dir), "--set", "scenario.duration=0.02"]) == 0
    assert read_ssp(ssp).experiment.max_stable_step == MAX_STEP
    capsys.readouterr()
    code = main(["simulate", str(ssp), "--step", "0.01", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    for fragment in ("--step", "0.01 s exceeds the largest stable step 0.004 s", "maxStableStep", "fix:",
                     "step <= 0.004 s"):
        assert fragment in err, err
    # a third-party SSP says nothing of a stable step: nothing is refused
    plain = tmp_path / "plain.ssp"
    with zipfile.ZipFile(ssp) as src, zipfile.ZipFile(plain, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "SystemStructure.ssd":
                data = data.replace(b' maxStableStep="0.004"', b"")
            dst.writestr(item, data)
    assert read_ssp(plain).experiment.max_stable_step is None
    assert main(["simulate", str(plain), "--step", "0.01", "--out", str(tmp_path / "p")]) == 0
