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

A run that hangs inside an FMU (its fmi2DoStep never returns) never reaches the next step, and
the handler above never runs while the main thread is in C code. So the command line also
starts a watchdog (`watchdog()`): a thread that learns of every SIGINT and SIGTERM through
Python's wake-up fd (signal.set_wakeup_fd: written by the C-level handler, whichever thread is
running; the handler above still runs as before, so nothing changes for a run that stops), and
that ends a command --timeout allows no longer (STATE.pending = TIMEOUT: the run in progress
ends "failed" at its next macro step). When the main thread is still inside the same FMU call
GRACE_SECONDS after the signal or the timeout, the watchdog calls `stuck((instance, call),
signum)` of the command line, which ends the runs in progress (`abandon`: their partial
results committed) and the process (os._exit). Nothing of it runs per macro step.
"""
from __future__ import annotations

import os
import select
import signal
import sys
import threading
import time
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


TIMEOUT = 0           # STATE.pending when the command's --timeout struck (no signal has number 0)
GRACE_SECONDS = 3.0   # how long the main thread may stay in one FMU call after a signal or the timeout


class _State:
    pending: int | None = None      # the first signal received and not yet acted upon (or TIMEOUT)
    deferring: int = 0              # > 0 while FMU code may run in the main thread
    timeout: float | None = None    # the command's --timeout [s], while the watchdog keeps it
    # the FMU call a frame of the main thread is in: (the frame making it, instance, call) or
    # None (runner/stopping.py sets the master's; the watchdog asks it only when a run does not stop)
    locate = None
    # the runs in progress, outermost first: abandon(hang) ends one from the watchdog thread
    # (runner/flow.py) and returns (t, the folder its results were committed to, or None)
    runs: list = []


STATE = _State()


def _handler(signum, frame):
    if STATE.pending is None or STATE.pending == TIMEOUT:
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


# -- the watchdog ---------------------------------------------------------------------------------

POLL_SECONDS = 0.25
_STOP = 255                          # the byte that ends the watchdog (no signal has this number)
ABANDONING = threading.Event()       # set once the watchdog ends the runs: the main thread must not write


@contextmanager
def watchdog(stuck, timeout: float | None = None, grace: float = GRACE_SECONDS):
    """Inside the block (under handled(), in the main thread; elsewhere a no-op): a thread that
    sees every SIGINT and SIGTERM, ends the command after `timeout` seconds (STATE.pending =
    TIMEOUT), and calls stuck((instance, call), signum) (signum None: the timeout) when the main
    thread is still in the same FMU call `grace` seconds after either; stuck is expected to end
    the process. See the module docstring."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    read, write = os.pipe()
    os.set_blocking(write, False)
    try:
        previous = signal.set_wakeup_fd(write, warn_on_full_buffer=False)
    except (ValueError, OSError):             # not the main interpreter: no watchdog
        os.close(read)
        os.close(write)
        yield
        return
    dog = _Watchdog(read, stuck, timeout, grace)
    STATE.timeout, STATE.runs = timeout, []
    ABANDONING.clear()
    dog.start()
    try:
        yield
    finally:
        signal.set_wakeup_fd(previous)
        try:
            os.write(write, bytes([_STOP]))
        except OSError:
            pass
        dog.join(timeout=5)
        STATE.timeout = None
        if STATE.pending == TIMEOUT:           # the command is over: later runs of this process are not timed
            STATE.pending = None
        os.close(write)
        if not dog.is_alive():
            os.close(read)


class _Watchdog(threading.Thread):
    def __init__(self, read_fd: int, stuck, timeout, grace):
        super().__init__(name="cosim-watchdog", daemon=True)
        self.fd, self.stuck, self.grace = read_fd, stuck, grace
        self.main = threading.main_thread().ident
        self.deadline = None if timeout is None else time.monotonic() + timeout

    def run(self):
        since, cause, seen = None, None, None      # when and why the run must end; the call last seen
        while True:
            now = time.monotonic()
            if since is not None:
                wait = POLL_SECONDS
            elif self.deadline is not None:
                wait = max(0.0, self.deadline - now)
            else:
                wait = None
            ready, _, _ = select.select([self.fd], [], [], wait)
            if ready:
                data = os.read(self.fd, 64)
                if not data or _STOP in data:
                    return
                signals = [b for b in data if b in SIGNALS]
                if signals and cause is None:      # the first signal (also after the timeout)
                    since, cause = since if since is not None else time.monotonic(), signals[0]
                    if STATE.pending is None or STATE.pending == TIMEOUT:
                        STATE.pending = cause      # the handler cannot run while C code does
            now = time.monotonic()
            if since is None and self.deadline is not None and now >= self.deadline:
                if STATE.pending is None:
                    STATE.pending = TIMEOUT
                since, self.deadline = now, None
            if since is None:
                continue
            call = _locate(sys._current_frames().get(self.main))     # (frame, instance, name) or None
            if call is not None and seen is not None and seen[0] is call[0] and seen[1:] == call[1:] \
                    and now >= since + self.grace:
                seen = None
                ABANDONING.set()
                self.stuck(call[1:], cause)
                return
            seen, call = call, None             # the same call at the next poll: hung since then


def _locate(frame):
    """The FMU call the main thread is in, by STATE.locate; None when it cannot tell."""
    if frame is None or STATE.locate is None:
        return None
    try:
        return STATE.locate(frame)
    except Exception:
        return None


def abandon(hang: str) -> list:
    """End the runs in progress from the watchdog thread, innermost first, the one hanging in
    the FMU call `hang` ("instance.call") among them: [(t, folder or None)] (see STATE.runs)."""
    ended = []
    for run in reversed(list(STATE.runs)):
        try:
            ended.append(run(hang))
        except Exception:                  # the process ends anyway: the others are still kept
            ended.append((None, None))
    return ended


def hold_if_abandoned():
    """The main thread, before it writes a run's results: if the watchdog is ending the runs
    (the FMU call returned at the last moment), wait for the end of the process instead."""
    if ABANDONING.is_set():
        threading.Event().wait()
