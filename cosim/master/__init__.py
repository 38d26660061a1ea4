"""A generic FMI 2.0 co-simulation master on fmpy, in libcosim's vocabulary: a
SystemStructure (instances, connections, start values) as data, a ModelDescription per FMU
file (read once), a Slave per running FMU instance,
the FixedStepAlgorithm and the error-controlled AdaptiveStepAlgorithm (how time advances), the Execution (initialize, step,
simulate_until, terminate), Observers (CSV recorder, time series) and Manipulators.
It knows nothing about drivers, roads or costs."""
from .algorithm import AdaptiveStepAlgorithm, FixedStepAlgorithm
from .errors import FmuCallFailed, StopRun, UserError
from .execution import Execution, ExecutionState, RunResult
from .manipulators import Manipulator
from .model_description import ModelDescription
from .observers import CsvRecorder, Observer, TimeSeries, read_results
from .slave import Slave
from .system import Connection, Instance, Port, SystemStructure

__all__ = ["AdaptiveStepAlgorithm", "FixedStepAlgorithm", "FmuCallFailed", "StopRun", "UserError", "Execution", "ExecutionState", "RunResult",
           "Manipulator", "ModelDescription", "CsvRecorder", "Observer", "TimeSeries", "read_results", "Slave", "Connection",
           "Instance", "Port", "SystemStructure"]
