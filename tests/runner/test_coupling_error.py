"""The coupling error arithmetic (cosim/runner/coupling_error.py) on closed forms."""
import numpy as np
import pytest

from cosim.runner.coupling_error import ORDER_RANGE, companion_steps, indicator, richardson

T = np.round(np.arange(0.0, 2.0 + 1e-9, 0.01), 9)


def runs_with_error(p, c=3.0, steps=(1e-3, 2e-3, 4e-3)):
    """y_h(t) = sin t + c h^p cos t: the error of the run at h is exactly c h^p max|cos|."""
    return {h: {"time": T, "y": np.sin(T) + c * h ** p * np.cos(T), "flat": np.ones_like(T)} for h in steps}


@pytest.mark.parametrize("p", [1.0, 2.0, 3.0])
def test_richardson_measures_the_order_and_finds_the_error(p):
    est = richardson(1e-3, runs_with_error(p))
    assert est["y"]["order"] == pytest.approx(p, abs=1e-9)
    assert est["y"]["max_abs"] == pytest.approx(3.0 * 1e-3 ** p, rel=1e-6)
    assert est["flat"]["max_abs"] == 0.0 and est["flat"]["order"] is None
    mid = richardson(2e-3, runs_with_error(p))                  # the run in the middle of the three
    assert mid["y"]["max_abs"] == pytest.approx(3.0 * 2e-3 ** p, rel=1e-6)


def test_an_order_outside_the_asymptotic_range_is_clamped_and_said():
    est = richardson(1e-3, runs_with_error(6.0, c=1e12))
    assert est["y"]["order"] == pytest.approx(6.0, abs=1e-3) and "clamped" in est["y"]["method"]
    assert ORDER_RANGE[1] < 6.0


def test_richardson_compares_at_the_times_all_three_recorded():
    runs = runs_with_error(2.0)
    runs[4e-3] = {k: v[::2] for k, v in runs[4e-3].items()}     # every 20 ms only
    assert richardson(1e-3, runs)["y"]["max_abs"] == pytest.approx(3e-6, rel=1e-3)


def test_companion_steps_stay_within_the_stable_step_and_divide_the_interval():
    assert companion_steps(1e-3, 0.008, 0.004) == (1e-3, 2e-3, 4e-3)
    assert companion_steps(1e-3, 0.01, 0.004) == (0.5e-3, 1e-3, 2e-3)      # 4 ms does not divide 10 ms
    assert companion_steps(4e-3, 0.008, 0.004) == pytest.approx((1e-3, 2e-3, 4e-3))


def test_the_interface_defect_of_a_parabola_is_h_squared_y_second():
    """y = a t^2: the defect of linear extrapolation over a step h is 2 a h^2, from any recording interval."""
    a, h = 0.7, 1e-3
    table = {"time": T, "src.y": a * T ** 2}
    found = indicator(table, h, [("src.y", "dst.u")])
    entry = found["interface_defect"]["src.y -> dst.u"]
    assert entry["max_abs"] == pytest.approx(2 * a * h ** 2, rel=1e-9)
    assert entry["of_peak"] == pytest.approx(2 * a * h ** 2 / (a * 4.0), rel=1e-9)
    assert found["warnings"] == []
    loud = indicator(table, 0.05, [("src.y", "dst.u")])            # 2500 times the defect
    assert len(loud["warnings"]) == 1 and "src.y" in loud["warnings"][0]


def test_the_energy_residual_of_a_bond_is_what_the_two_sides_disagree_on():
    """e = t^2 (defect 2 h^2), f = 1 (defect 0): residual |-(2 h^2) * 1| against |e f| = t^2."""
    h = 1e-3
    table = {"time": T, "e": T ** 2, "f": np.ones_like(T), "angle": T.copy()}
    found = indicator(table, h, [], bonds=[("e", "f", True), ("e", "angle", False)])
    # 2 h^2 at every inner sample, 0 at the two ends (no second difference there), by the trapezoid rule
    expected = 2 * h ** 2 * (T[-1] - T[0] - 0.01) / np.trapezoid(T ** 2, T)
    assert found["energy_residual"]["e x f"] == pytest.approx(expected, rel=1e-6)
    assert found["energy_residual"]["e x angle"] == pytest.approx(expected, rel=1e-6)   # the rate of t is 1
