"""SIGINT and SIGTERM without harm: a signal never lands inside an FMU's code.

A pythonfmu FMU runs its Python code in this interpreter, so a KeyboardInterrupt raised while
an FMU steps would be caught by the FMU and turned into fmi2Error ("Fatal py exception"): the
run would be reported, and cached, as a failed simulation. Instead, while FMU code may run
(`deferred()`), the handler only notes the signal; the execution looks at `STATE.pending`
between macro steps and ends the run as "interrupted". Anywhere else the handler raises
`Interrupted` at once.

    with interrupt.handled():          # the command line: SIGINT and SIGTERM -> Interrupted
        ...
        with interrupt.deferred():     # the execution: the signal is noted, not raised
            ...
            if interrupt.STATE.pending: stop between two steps
"""
from __future__ import annotations

import signal
import threading
from contextlib import contextmanager

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Interrupted(BaseException):
    """The process got SIGINT or SIGTERM. A BaseException, like KeyboardInterrupt, so that no
    `except Exception` of a run or a study can mistake it for a failed simulation."""

    def __init__(self, signum: int):
        self.signum = signum
        super().__init__(signal.Signals(signum).name)

    @property
    def name(self) -> str:
        return signal.Signals(self.signum).name

    @property
    def exit_code(self) -> int:                  # the shell's convention: 128 + signal number
        return 128 + self.signum

    def __reduce__(self):
        return type(self), (self.signum,)


class _State:
    pending: int | None = None      # the first signal received and not yet acted upon
    deferring: int = 0              # > 0 while FMU code may run in the main thread


STATE = _State()


def _handler(signum, frame):
    if STATE.pending is None:
        STATE.pending = signum
    if not STATE.deferring:
        raise Interrupted(signum)


@contextmanager
def handled():
    """SIGINT and SIGTERM raise Interrupted (or are deferred, see deferred()) inside the block;
    the earlier handlers are restored after it. Only in the main thread (Python's rule for
    signal handlers); elsewhere a no-op."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.getsignal(s) for s in SIGNALS}
    STATE.pending, STATE.deferring = None, 0
    for s in SIGNALS:
        signal.signal(s, _handler)
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


@contextmanager
def deferred():
    """Inside: a signal is only noted in STATE.pending (FMU code may be running)."""
    STATE.deferring += 1
    try:
        yield
    finally:
        STATE.deferring -= 1


WORKER_SIGNALS = {signal.SIGINT, signal.SIGTERM}


@contextmanager
def blocked_while_starting_a_worker():
    """Around the start of a worker process: SIGINT and SIGTERM blocked in this thread, so that
    the new process starts with them blocked (the mask survives fork and exec) and a Ctrl-C at
    that moment cannot kill it with a traceback before ignore_in_worker; in this process a
    signal that came meanwhile is delivered when the block ends."""
    old = signal.pthread_sigmask(signal.SIG_BLOCK, WORKER_SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def ignore_in_worker():
    """A study's worker process: Ctrl-C in a terminal reaches the whole process group, but only
    the parent decides; it stops the workers itself (studies/runs.py). Then the signals the
    worker was started with blocked are let through: a pending SIGINT is dropped (ignored), a
    SIGTERM ends the worker."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, WORKER_SIGNALS)
