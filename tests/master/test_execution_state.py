"""Saving and restoring a whole execution (cosim.master.Execution.save_state / restore_state) on
the NMS system: the continuation is bit-identical, also in a fresh execution."""
import numpy as np
import pytest

from cosim.master import TimeSeries, UserError
from cosim.nms.system import build
from cosim.nms import scenarios as scenario


def execution(fmu_dir, sets=()):
    sc = scenario.read("dlc_80")
    scenario.apply_overrides(sc, ["scenario.duration=3", *sets])
    series = TimeSeries()
    ex, _, _ = build.prepare(sc, fmu_dir, observers=[series])
    ex.initialize()
    return ex, series


def rows_after(series, t):
    rows = np.array(series.rows)
    return rows[rows[:, 0] > t + 1e-9]


def test_restore_continues_bit_identically_in_the_same_and_in_a_fresh_execution(fmu_dir):
    ex, series = execution(fmu_dir)
    assert ex.simulate_until(1.5).status == "ok"       # into the lane change
    state = ex.save_state()
    assert ex.simulate_until(3.0).status == "ok"
    first = rows_after(series, 1.5)
    ex.restore_state(state)
    assert ex.time == pytest.approx(1.5)
    assert ex.simulate_until(3.0).status == "ok"
    second = rows_after(series, 1.5)[len(first):]
    ex.terminate()
    fresh, fresh_series = execution(fmu_dir)
    fresh.restore_state(state)
    assert fresh.simulate_until(3.0).status == "ok"
    third = rows_after(fresh_series, 1.5)
    fresh.terminate()
    uninterrupted, u_series = execution(fmu_dir)
    uninterrupted.simulate_until(3.0)
    uninterrupted.terminate()
    reference = rows_after(u_series, 1.5)
    assert np.abs(first).max() > 1.0
    assert first.tobytes() == second.tobytes() == third.tobytes() == reference.tobytes()


def test_a_state_from_other_fmus_is_refused_before_any_fmu_call(fmu_dir, tmp_path):
    ex, _ = execution(fmu_dir)
    state = ex.save_state()
    ex.terminate()
    import build_fmus
    other_dir = tmp_path / "other"
    build_fmus.build(other_dir)                         # same sources, new GUIDs
    other, _ = execution(other_dir)
    with pytest.raises(UserError, match="another build"):
        other.restore_state(state)
    other.terminate()
