"""The tool's stopping policy for an execution: SIGINT and SIGTERM end a run between two macro
steps as "interrupted", and never land inside FMU code (cosim/interrupt.py); the command's
--timeout ends it there as "failed". A run that hangs inside an FMU call is ended by the
command line's watchdog, which asks the master where it hangs (execution.fmu_call_in)."""
from __future__ import annotations

from contextlib import contextmanager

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


PROGRESS_DELAY = 2.0      # s of wall time before the line appears: a short run stays silent
PROGRESS_EVERY = 0.01     # fraction of the run between two updates of the line


@contextmanager
def progress_line(execution: Execution, stop_time: float, label: str):
    """A progress line on stderr for the run of `execution` up to stop_time, shown only when
    stderr is a terminal (tqdm's disable=None) and the run takes more than PROGRESS_DELAY s.
    It wraps step_finished only then: a run into a pipe or a file does no more per step."""
    from tqdm import tqdm
    bar = tqdm(total=round(stop_time, 6), unit="s", desc=label, delay=PROGRESS_DELAY, disable=None,
               bar_format="{desc}: {percentage:3.0f}%|{bar}| t = {n:.1f} of {total:g} s [{elapsed}<{remaining}]")
    if bar.disable:
        yield
        return
    inner, every, shown = execution.step_finished, PROGRESS_EVERY * stop_time, [0.0]

    def step_finished(t: float):
        if t - shown[0] >= every:
            bar.update(t - shown[0])
            shown[0] = t
        return inner(t) if inner is not None else None

    execution.step_finished = step_finished
    try:
        yield
    finally:
        execution.step_finished = inner
        bar.update(max(0.0, getattr(execution, "time", shown[0]) - shown[0]))     # where the run ended
        bar.close()
