"""The tool's stopping policy (cosim/runner/stopping.py): a signal noted in interrupt.STATE ends
an interruptible execution between two macro steps as "interrupted", the samples so far kept;
signals are deferred while FMU code runs."""
import signal

import pytest

from cosim import interrupt
from cosim.master import FixedStepAlgorithm, Observer, TimeSeries
from cosim.master import slave as slave_module
from cosim.runner import flow
from cosim.runner.outputs import OutputFolder
from cosim.runner.stopping import interruptible
from cosim.runner.summary import RunSummary, Status

H = 0.01                     # the macro step of these runs


class SignalAt(Observer):
    """Notes SIGTERM at t (as the handler under interrupt.handled() would) and whether signals
    were deferred at every sample."""

    def __init__(self, t):
        self.t, self.deferred = t, []

    def observe(self, t, values):
        self.deferred.append(interrupt.STATE.deferring > 0)
        if t >= self.t - 1e-9:
            interrupt.STATE.pending = signal.SIGTERM


@pytest.fixture
def clean_state():
    yield
    interrupt.STATE.pending = None


def test_a_signal_noted_mid_run_ends_it_as_interrupted_at_the_next_step(system, clean_state):
    series, sig = TimeSeries(), SignalAt(0.3)
    try:
        result = interruptible(system(), FixedStepAlgorithm(H), H, observers=[series, sig]).run(until=1.0)
    finally:
        interrupt.STATE.pending = None
    assert result.status == Status.INTERRUPTED and "SIGTERM" in result.message and "t = 0.3000 s" in result.message
    assert result.t_end == pytest.approx(0.3) and result.steps == 30
    t = series.table()["time"]
    assert len(t) == 31 and t[-1] == pytest.approx(0.3)               # every sample up to the signal kept
    assert all(sig.deferred)                                          # observers run inside the FMU calls
    assert interrupt.STATE.deferring == 0 and slave_module._SLAVES_BY_INSTANCE == {}


def test_without_a_signal_the_run_is_complete(system):
    result = interruptible(system(), FixedStepAlgorithm(H), H).run(until=0.5)
    assert result.status == Status.OK and result.steps == 50


def test_an_interrupted_run_through_the_flow_keeps_its_results(system, tmp_path, clean_state):
    out = tmp_path / "out"
    try:
        summary = flow.execute(interruptible(system(), FixedStepAlgorithm(H), H, observers=[SignalAt(0.2)]), 1.0,
                               RunSummary.begin({"name": "trivial", "status": Status.RUNNING}),
                               OutputFolder(out, "--out", owned=("results.csv", "summary.json")))
    finally:
        interrupt.STATE.pending = None
    assert summary.status is Status.INTERRUPTED and summary.record["partial"] is True and summary.written
    assert summary.t_end == pytest.approx(0.2) and "SIGTERM" in summary.message
    assert summary.status.exit_code(signal.SIGTERM) == 143
    assert len((out / "results.csv").read_text().splitlines()) == 1 + 21
