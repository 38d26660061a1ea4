"""The tool's stopping policy for an execution: SIGINT and SIGTERM end a run between two macro
steps as "interrupted", and never land inside FMU code (cosim/interrupt.py); the command's
--timeout ends it there as "failed". A run that hangs inside an FMU call is ended by the
command line's watchdog, which asks the master where it hangs (execution.fmu_call_in)."""
from __future__ import annotations

from .. import interrupt
from ..master import Execution, StopRun
from ..master.execution import fmu_call_in
from .summary import Status


def stop_on_signal(t: float):
    """step_finished of every execution of the tool: a signal noted under interrupt.handled()
    ends the run before the next macro step."""
    if interrupt.STATE.pending is not None:
        raise stop_run(t)


def stop_run(t: float, hang: str = "") -> StopRun:
    """How a run ends at t once a signal or the timeout is pending: interrupted (SIGINT, SIGTERM)
    or failed (the timeout); hang: the FMU call it could not leave, if any."""
    pending = interrupt.STATE.pending
    where = f" in {hang}, which did not return" if hang else ""
    if pending == interrupt.TIMEOUT:
        return StopRun(Status.FAILED.value, f"timeout after {interrupt.STATE.timeout:g} s (--timeout) "
                       f"at t = {t:.4f} s{where}")
    return StopRun(Status.INTERRUPTED.value, f"{interrupt.Interrupted(pending).name} at t = {t:.4f} s{where}")


def interruptible(system, algorithm, output_interval=None, manipulators=(), observers=()) -> Execution:
    """An Execution that a signal stops cleanly: signals deferred while FMU code runs, the run
    ended as "interrupted" before the next macro step."""
    interrupt.STATE.locate = fmu_call_in          # for the watchdog: where a run hangs
    return Execution(system, algorithm, output_interval, manipulators, observers,
                     step_finished=stop_on_signal, fmu_calls=interrupt.deferred)
