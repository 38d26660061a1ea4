"""The tool's stopping policy for an execution: SIGINT and SIGTERM end a run between two macro
steps as "interrupted", and never land inside FMU code (cosim/interrupt.py)."""
from __future__ import annotations

from .. import interrupt
from ..master import Execution, StopRun
from .summary import Status


def stop_on_signal(t: float):
    """step_finished of every execution of the tool: a signal noted under interrupt.handled()
    ends the run before the next macro step."""
    if interrupt.STATE.pending is not None:
        raise StopRun(Status.INTERRUPTED.value, f"{interrupt.Interrupted(interrupt.STATE.pending).name} at t = {t:.4f} s")


def interruptible(system, algorithm, output_interval=None, manipulators=(), observers=()) -> Execution:
    """An Execution that a signal stops cleanly: signals deferred while FMU code runs, the run
    ended as "interrupted" before the next macro step."""
    return Execution(system, algorithm, output_interval, manipulators, observers,
                     step_finished=stop_on_signal, fmu_calls=interrupt.deferred)
