"""The SignalSource FMU (an [[input]] in an SSP): at every communication point t_k its output is
exactly the value cosim run's manipulator adds at t_k, for every shape; its state continues; bad
parameters and steps are refused with a message."""
import pytest

from cosim.master import Execution, FixedStepAlgorithm, Instance, SystemStructure, TimeSeries
from cosim.master.execution import RunResult
from cosim.master.manipulators import Manipulator
from cosim.nms.system.wiring import SIGNAL_SOURCE
from nms_models.signals import make_shape, source_parameters

from tests.nms_models.test_signals import EVERY_SHAPE

H = 1e-3


def source(fmu_dir, start_values):
    system = SystemStructure({"src": Instance("src", fmu_dir / f"{SIGNAL_SOURCE}.fmu", start_values)})
    series = TimeSeries()
    execution = Execution(system, FixedStepAlgorithm(H), H, observers=[series])
    return execution, series


@pytest.mark.parametrize("shape, fields", EVERY_SHAPE)
def test_the_output_at_t_k_is_the_manipulators_value_at_t_k_bit_for_bit(fmu_dir, shape, fields):
    gain = 1 / 0.0215                         # a front-axle force on the rack: F / e
    execution, series = source(fmu_dir, {"shape": shape, **source_parameters(shape, fields), "gain": gain})
    result = execution.run(until=14.0)
    assert isinstance(result, RunResult) and result.status == "ok"
    table = series.table()
    manipulator = Manipulator("src", "y", make_shape(shape, fields), gain)
    expected = [manipulator.value(k * H) for k in range(len(table["time"]))]
    assert len(expected) == 14001 and list(table["src.y"]) == expected


def test_a_restored_state_continues_bit_for_bit(fmu_dir):
    shape, fields = EVERY_SHAPE[3]                 # a tapered sine
    execution, series = source(fmu_dir, {"shape": shape, **source_parameters(shape, fields)})
    execution.initialize()
    execution.simulate_until(1.0)
    state = execution.save_state()
    execution.simulate_until(2.0)
    first = list(series.table()["src.y"][-1000:])
    execution.restore_state(state)
    execution.simulate_until(2.0)
    assert list(series.table()["src.y"][-1000:]) == first
    execution.terminate()


@pytest.mark.parametrize("values, message", [
    ({"shape": "table", "points": 1, "time_1": 0.0}, "points = 1 is outside [2, 32] for a table"),
    ({"shape": "sine", "frequency": -1.0}, "frequency = -1 is outside (0, inf)"),
    ({"shape": "sweep", "start": 0.0, "stop": 1.0, "f_start": 1.0, "f_stop": 1.0}, "the sweep of these parameters"),
])
def test_parameters_without_a_time_function_are_refused_with_the_reason(fmu_dir, values, message):
    execution, _ = source(fmu_dir, values)
    result = execution.run(until=0.01)
    assert result.status == "failed" and message in result.message, result.message
