"""The generic master on trivial FMUs: Jacobi exchange with linear transformations,
manipulators, stepping in pieces, the observer lifecycle, stops, failures and bad input."""
import numpy as np
import pytest

from cosim.master import (Connection, Execution, FixedStepAlgorithm, Instance, Manipulator, Observer, Port,
                          StopRun, SystemStructure, TimeSeries, UserError)
from cosim.master import slave as slave_module

from trivial_fmus import build

H = 0.01


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    return build(tmp_path_factory.mktemp("trivial_fmus"))


def system(fmus, slope=2.0, factor=1.0, offset=0.0, x0=0.5, fail_at=1e9):
    """ramp.y -> integrator.u through factor * y + offset."""
    return SystemStructure(
        {"ramp": Instance("ramp", fmus["Ramp"], {"slope": slope}),
         "integrator": Instance("integrator", fmus["Integrator"], {"x0": x0, "fail_at": fail_at},
                                {"u": Port("u", factor, offset)})},
        (Connection(("ramp", "y"), ("integrator", "u")),))


def jacobi_closed_form(n, slope, a, b, x0, extra=0.0):
    """x_n with u_k = a * slope * t_k + b + extra sampled at t_k = k h (Jacobi: the ramp's output at t_k
    is slope * t_k) and x_{k+1} = x_k + h u_k."""
    return x0 + a * slope * H * H * n * (n - 1) / 2 + (b + extra) * n * H


def test_jacobi_exchange_applies_the_port_transformation(fmus):
    series = TimeSeries()
    ex = Execution(system(fmus, slope=2.0, factor=3.0, offset=0.25), FixedStepAlgorithm(H), H, observers=[series])
    result = ex.run(until=1.0)
    assert result.status == "ok" and result.steps == 100 and result.t_end == pytest.approx(1.0)
    t = series.table()
    assert t["integrator.x"][-1] == pytest.approx(jacobi_closed_form(100, 2.0, 3.0, 0.25, 0.5), rel=1e-12)
    assert t["ramp.y"][-1] == pytest.approx(2.0, rel=1e-12)
    assert list(t) == ["time", "ramp.y", "integrator.x"]


def test_a_manipulator_adds_its_signal_to_the_input(fmus):
    series = TimeSeries()
    ex = Execution(system(fmus, slope=1.0), FixedStepAlgorithm(H), H,
                   manipulators=[Manipulator("integrator", "u", lambda t: 1.0, gain=0.5)], observers=[series])
    ex.run(until=0.5)
    assert series.table()["integrator.x"][-1] == pytest.approx(jacobi_closed_form(50, 1.0, 1.0, 0.0, 0.5, 0.5),
                                                                rel=1e-12)


def test_stepping_in_pieces_equals_one_run(fmus):
    whole, pieces = TimeSeries(), TimeSeries()
    Execution(system(fmus), FixedStepAlgorithm(H), 0.05, observers=[whole]).run(until=1.0)
    ex = Execution(system(fmus), FixedStepAlgorithm(H), 0.05, observers=[pieces])
    ex.initialize()
    ex.step()
    ex.step()
    assert ex.time == pytest.approx(0.02)
    assert ex.simulate_until(0.4).status == "ok"
    assert ex.simulate_until(1.0).steps == 100
    ex.terminate()
    assert np.array_equal(pieces.rows, whole.rows)


class Lifecycle(Observer):
    def __init__(self):
        self.calls = []

    def start(self, columns):
        self.calls.append(("start", tuple(columns)))

    def observe(self, t, values):
        self.calls.append(("observe", round(t, 9)))

    def stop(self, result):
        self.calls.append(("stop", result.status))


def test_observers_start_observe_at_the_output_interval_and_stop_once(fmus):
    obs = Lifecycle()
    Execution(system(fmus), FixedStepAlgorithm(H), 0.1, observers=[obs]).run(until=0.5)
    assert obs.calls[0] == ("start", ("ramp.y", "integrator.x"))
    assert [c[1] for c in obs.calls if c[0] == "observe"] == [0.0, 0.1, 0.2, 0.3, 0.4, 0.5]
    assert obs.calls[-1] == ("stop", "ok") and sum(c[0] == "stop" for c in obs.calls) == 1


class StopAbove(Observer):
    def observe(self, t, values):
        if values[1] > 0.6:
            raise StopRun("uncontrollable", f"x above 0.6 at t = {t:.2f}")


def test_an_observer_stops_the_run_with_its_status_and_samples_so_far_kept(fmus):
    series = TimeSeries()
    result = Execution(system(fmus, slope=2.0), FixedStepAlgorithm(H), H, observers=[series, StopAbove()]).run(until=2.0)
    assert result.status == "uncontrollable" and "above 0.6" in result.message
    x = series.table()["integrator.x"]
    assert x[-1] > 0.6 >= x[-2] and result.t_end == pytest.approx(series.table()["time"][-1])
    assert slave_module._SLAVES_BY_INSTANCE == {}


def test_an_fmu_error_fails_the_run_with_that_fmus_own_message(fmus):
    obs = Lifecycle()
    result = Execution(system(fmus, fail_at=0.3), FixedStepAlgorithm(H), H, observers=[obs]).run(until=1.0)
    assert result.status == "failed" and "integrator: Integrator: told to fail" in result.message
    assert result.t_end == pytest.approx(0.3) and obs.calls[-1] == ("stop", "failed")
    ex = Execution(system(fmus, fail_at=0.3), FixedStepAlgorithm(H))
    with pytest.raises(RuntimeError, match="initialize"):
        ex.simulate_until(1.0)
    ex.initialize()
    assert ex.simulate_until(1.0).status == "failed"
    with pytest.raises(RuntimeError, match="ended"):
        ex.simulate_until(2.0)
    ex.terminate()


@pytest.mark.parametrize("change, fragment", [
    (lambda s: (Connection(("ramp", "z"), ("integrator", "u")),), "has no variable 'z'"),
    (lambda s: (Connection(("integrator", "u"), ("ramp", "y")),), "causality"),
])
def test_bad_connections_are_refused_before_anything_runs(fmus, change, fragment):
    s = system(fmus)
    s.connections = change(s)
    with pytest.raises(UserError, match=fragment):
        Execution(s, FixedStepAlgorithm(H))


def test_a_start_value_of_the_wrong_type_or_name_is_refused(fmus):
    s = system(fmus)
    s.instances["ramp"].start_values = {"slope": "steep"}
    with pytest.raises(UserError, match="not a Real"):
        Execution(s, FixedStepAlgorithm(H))
    s.instances["ramp"].start_values = {"slop": 1.0}
    with pytest.raises(UserError, match="slope"):
        Execution(s, FixedStepAlgorithm(H))
    with pytest.raises(UserError, match="> 0"):
        FixedStepAlgorithm(0.0)


def test_parameter_values_report_start_values_and_defaults(fmus):
    values = Execution(system(fmus, slope=3.0), FixedStepAlgorithm(H)).parameter_values()
    assert values == {"ramp": {"slope": 3.0}, "integrator": {"x0": 0.5, "fail_at": 1e9}}


def test_a_non_finite_output_fails_the_run_naming_instance_port_and_time_and_is_never_observed(fmus):
    """slope = inf: the ramp's y = slope * t is inf from the first step on; the integrator would
    turn it into inf or NaN and be blamed. The master stops at that exchange."""
    series = TimeSeries()
    ex = Execution(system(fmus, slope=float("inf")), FixedStepAlgorithm(H), H, observers=[series])
    result = ex.run(until=1.0)
    assert result.status == "failed" and result.steps == 1
    assert "ramp: output y is inf" in result.message and "t = 0.0100 s" in result.message
    assert list(series.table()["time"]) == [0.0] and np.isfinite(series.rows).all()


def test_step_finished_false_ends_the_run_between_two_steps_as_stopped(fmus):
    """The caller's stop policy (FMPy's step_finished): asked before every macro step; False ends
    the run there, the samples so far kept, every instance terminated."""
    series = TimeSeries()
    ex = Execution(system(fmus), FixedStepAlgorithm(H), H, observers=[series], step_finished=lambda t: t < 0.5 - 1e-9)
    result = ex.run(until=1.0)
    assert result.status == "stopped" and "t = 0.5000" in result.message
    assert result.t_end == pytest.approx(0.5) and series.table()["time"][-1] == pytest.approx(0.5)
    assert slave_module._SLAVES_BY_INSTANCE == {}


def test_the_time_series_is_allocated_once_for_the_rows_it_expects(fmus):
    """Memory known before the run and flat during it: one array for the expected rows."""
    series = TimeSeries(rows=101)
    ex = Execution(system(fmus), FixedStepAlgorithm(H), H, observers=[series])
    ex.initialize()
    allocated = series._data
    ex.simulate_until(1.0)
    ex.terminate()
    assert series._data is allocated and len(series.rows) == 101
    grown = TimeSeries(rows=16)                   # an estimate too small: it doubles, nothing is lost
    Execution(system(fmus), FixedStepAlgorithm(H), H, observers=[grown]).run(until=1.0)
    assert np.array_equal(grown.rows, series.rows)


def test_extracted_fmus_unused_for_a_week_are_removed_when_another_is_extracted(fmus, tmp_path, monkeypatch):
    """Every rebuild of an FMU is new content and a new shared extraction: the ones no process
    has instantiated for UNUSED_DAYS go, and so does the partial extraction of a dead process;
    folders in use (touched at every instantiation) stay."""
    import os
    import time
    from pathlib import Path
    root = tmp_path / "fmus"
    monkeypatch.setattr(slave_module, "extraction_root", lambda: root)
    monkeypatch.setattr(slave_module, "_UNZIPPED", {})
    root.mkdir()
    week_ago = time.time() - (slave_module.UNUSED_DAYS + 1) * 86400
    stale, recent = root / "DriverNMS-0000", root / "DriverNMS-1111"
    dead = root / ".DriverNMS-2222.abc.999999999.partial"
    for folder in (stale, recent, dead):
        (folder / "resources").mkdir(parents=True)
    os.utime(stale, (week_ago, week_ago))
    in_use = slave_module._unzipped(fmus["Ramp"])               # extracted: the stale one goes
    assert sorted(p.name for p in root.iterdir()) == sorted([recent.name, Path(in_use).name])
    os.utime(in_use, (week_ago, week_ago))
    assert slave_module._unzipped(fmus["Ramp"]) == in_use         # used again: its mtime is renewed
    assert os.stat(in_use).st_mtime > week_ago + 86400
    slave_module._unzipped(fmus["Integrator"])
    assert Path(in_use).is_dir() and recent.is_dir()
    ex = Execution(system(fmus), FixedStepAlgorithm(H), H)
    assert ex.run(until=0.1).status == "ok"
