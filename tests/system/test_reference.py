"""Co-simulation against the monolithic reference of the same equations (interpretations H1, H3)."""
import numpy as np
import pytest

from cosim.nms import scenario
from cosim.nms.reference import MonolithicReference

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def dlc_reference(fmu_dir):
    sc = scenario.load("dlc_80")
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
    sc = scenario.load("dlc_80")
    scenario.apply_overrides(sc, sets)
    _, data, _ = run_scenario("dlc_80", sets=tuple(sets))
    ref = MonolithicReference(sc).run(sc.experiment.duration, data["time"])
    assert np.max(np.abs(data["vehicle.Y"] - ref["vehicle.Y"])) < 0.01            # measured 0.28 mm
    peak = np.max(np.abs(ref["driver.T_hand"]))
    assert np.max(np.abs(data["driver.T_hand"] - ref["driver.T_hand"])) < 0.05 * peak   # measured 0.3 %
