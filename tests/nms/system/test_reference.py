"""Co-simulation against the monolithic reference of the same equations (interpretations H1, H3)."""
import numpy as np
import pytest

from cosim.nms import scenarios as scenario
from cosim.nms.system.reference import MonolithicReference

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def dlc_reference(fmu_dir):
    sc = scenario.read("dlc_80")
    duration = sc.experiment.duration
    times = np.round(np.arange(0.0, duration + 1e-9, 1e-3), 9)
    return MonolithicReference(sc).run(duration, times)


def errors(run_scenario, ref, step):
    _, data, _ = run_scenario("dlc_80", step=step, output_interval=step)
    t = data["time"]
    idx = np.rint(t / 1e-3).astype(int)
    dY = np.max(np.abs(data["vehicle.Y"] - ref["vehicle.Y"][idx]))
    dT = np.max(np.abs(data["driver.T_hand"] - ref["driver.T_hand"][idx]))
    return dY, dT, data


def test_cosimulation_matches_the_reference_at_1_ms(run_scenario, dlc_reference):
    dY, dT, _ = errors(run_scenario, dlc_reference, 1e-3)
    peak = np.max(np.abs(dlc_reference["driver.T_hand"]))
    assert dY < 0.01                         # measured 1.3 mm
    assert dT < 0.05 * peak                  # measured 0.24 % of the peak


def test_error_shrinks_with_second_order_as_the_macro_step_halves(run_scenario, dlc_reference):
    dY2, dT2, _ = errors(run_scenario, dlc_reference, 2e-3)
    dY1, dT1, _ = errors(run_scenario, dlc_reference, 1e-3)
    order_Y, order_T = np.log2(dY2 / dY1), np.log2(dT2 / dT1)
    assert order_Y > 1.8 and order_T > 1.8   # measured 1.98 and 1.99


def test_no_macro_step_ripple_in_the_hand_torque(run_scenario, dlc_reference):
    """A ripple at the macro-step rate would show in the second difference of T_hand sampled
    at every step; ours equals the reference's (smooth) second difference to 1 %."""
    _, _, data = errors(run_scenario, dlc_reference, 1e-3)
    d2_cosim = np.diff(data["driver.T_hand"], 2)
    d2_ref = np.diff(dlc_reference["driver.T_hand"], 2)
    assert np.max(np.abs(d2_cosim - d2_ref)) < 0.01 * np.max(np.abs(d2_ref))
    alternating = np.abs(np.mean(data["driver.T_hand"] * (-1.0) ** np.arange(len(d2_cosim) + 2)))
    assert alternating < 1e-4                 # Nyquist-rate component, Nm


def test_smith_predictor_variant_matches_the_reference_at_1_ms(run_scenario):
    sets = ['driver.visual_delay="smith"']
    sc = scenario.read("dlc_80")
    scenario.apply_overrides(sc, sets)
    _, data, _ = run_scenario("dlc_80", sets=tuple(sets))
    ref = MonolithicReference(sc).run(sc.experiment.duration, data["time"])
    assert np.max(np.abs(data["vehicle.Y"] - ref["vehicle.Y"])) < 0.01            # measured 0.28 mm
    peak = np.max(np.abs(ref["driver.T_hand"]))
    assert np.max(np.abs(data["driver.T_hand"] - ref["driver.T_hand"])) < 0.05 * peak   # measured 0.3 %


def run_with_steps(fmu_dir, steps):
    """dlc_80 on our master's exchange, the communication step changing as given; rows at
    every communication point: (t, Y, T_hand)."""
    from cosim.nms.system import build
    sc = scenario.read("dlc_80")
    ex, _, _ = build.prepare(sc, fmu_dir)
    ex.initialize()
    algorithm, vehicle, driver = ex.algorithm, ex.slaves["vehicle"], ex.slaves["driver"]
    vrs = ([vehicle.variables["Y"].valueReference], [driver.variables["T_hand"].valueReference])
    t, rows = 0.0, []
    for h in steps:
        algorithm.h = h
        algorithm.do_step(t)
        t += h
        algorithm.exchange(t)
        rows.append((t, vehicle.fmu.getReal(vrs[0])[0], driver.fmu.getReal(vrs[1])[0]))
    ex.terminate()
    return np.array(rows)


def test_changing_communication_steps_keep_the_accuracy_of_the_steps_used(fmu_dir, run_scenario, dlc_reference):
    """A host that changes the step (1, 2 and 0.5 ms blocks, 0.2-0.4 s each) gets the error of
    steps of those sizes, checked against the reference at every communication point."""
    duration = scenario.read("dlc_80").experiment.duration
    block = [1e-3] * 200 + [2e-3] * 200 + [0.5e-3] * 400
    steps = (block * int(np.ceil(duration / 0.8)))
    steps = steps[:int(np.searchsorted(np.cumsum(steps), duration - 1e-9)) + 1]
    rows = run_with_steps(fmu_dir, steps)
    k = np.rint(rows[:, 0] / 1e-3)
    on_grid = np.abs(rows[:, 0] - k * 1e-3) < 1e-9          # the reference is sampled every 1 ms
    rows, idx = rows[on_grid], k[on_grid].astype(int)
    dY = np.max(np.abs(rows[:, 1] - dlc_reference["vehicle.Y"][idx]))
    dT = np.max(np.abs(rows[:, 2] - dlc_reference["driver.T_hand"][idx]))
    dY2, dT2, _ = errors(run_scenario, dlc_reference, 2e-3)
    print(f"variable steps: dY {dY:.3g} m, dT {dT:.3g} Nm; fixed 2 ms: dY {dY2:.3g} m, dT {dT2:.3g} Nm")
    assert dY < 1.5 * dY2 and dT < 1.5 * dT2                # measured 1.06 and 1.17 times


EPS_FIRST_3_S = ('scenario.parameter_set="eps_car"', "scenario.duration=3.0")


def test_eps_car_converges_to_the_reference_of_the_same_eps_code(run_scenario):
    """The lane change's first 3 s (both lane changes' first half) with the EPS car: the FMU's
    EPS (nms_models/steering.py, RK4 substeps) against the reference's DOP853 of the same
    derivatives; the co-simulation error falls with the square of the macro step."""
    sc = scenario.read("dlc_80")
    scenario.apply_overrides(sc, list(EPS_FIRST_3_S))
    _, fine, _ = run_scenario("dlc_80", step=1e-3, sets=EPS_FIRST_3_S, output_interval=2e-3)
    _, coarse, _ = run_scenario("dlc_80", step=2e-3, sets=EPS_FIRST_3_S, output_interval=2e-3)
    ref = MonolithicReference(sc).run(sc.experiment.duration, fine["time"])
    peak = np.max(np.abs(ref["driver.T_hand"]))
    dT1, dT2 = (np.max(np.abs(d["driver.T_hand"] - ref["driver.T_hand"])) for d in (fine, coarse))
    dY1 = np.max(np.abs(fine["vehicle.Y"] - ref["vehicle.Y"]))
    print(f"EPS car: dT {dT1:.3g} Nm at 1 ms, {dT2:.3g} Nm at 2 ms (peak {peak:.3g}); dY {dY1:.3g} m")
    assert dY1 < 0.005 and dT1 < 0.01 * peak                # measured 0.26 mm, 0.12 % of the peak
    assert np.log2(dT2 / dT1) > 1.8                          # measured 1.99
