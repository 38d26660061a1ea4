"""How a run ended (Status, with the command line's exit code of each) and its typed summary
(RunSummary: what every caller reads as attributes, the rest of summary.json as a record).

How far the typed object travels: a run (cosim/nms/system/run.py `run`, cosim/runner/ssp_run.py
`simulate`, both through cosim/runner/flow.py) returns a RunSummary to the command line, to the
report's time-series runs (Batch.run_into) and to the tests. The run cache and the studies
keep plain dicts of strings (cosim/studies/runs.py `result_of`: status, message, metrics):
JSON on disk and across worker processes. A Status is a str, so a comparison with a Status
member holds for both (`result["status"] == Status.OK`), and a Status is a dictionary key
interchangeable with its string.

Light on purpose (enum and dataclasses only): the command line imports it before the heavy
imports (cosim/cli.py)."""
from __future__ import annotations

import enum
from dataclasses import dataclass, field


class Status(str, enum.Enum):
    """How a run ended; the value is what summary.json and the run cache record."""
    OK = "ok"
    FAILED = "failed"                       # an FMU refused a call or diverged (a NaN output)
    UNCONTROLLABLE = "uncontrollable"       # the controllability watch stopped it (the car left the road)
    INTERRUPTED = "interrupted"             # SIGINT or SIGTERM, between two macro steps
    STOPPED = "stopped"                     # step_finished (or an observer, with a status of its own) ended it
    RUNNING = "running"                     # only in the summary.json staged while the run goes on

    # the plain string everywhere: in messages, f-strings, JSON, and as a dictionary key
    __str__ = str.__str__
    __format__ = str.__format__
    __hash__ = str.__hash__

    def exit_code(self, signum: int | None = None) -> int:
        """The command line's exit code for a run that ended so: 0 ok, 3 uncontrollable, 4 failed
        or stopped; interrupted: 128 + the signal's number (the shell's convention), 4 when the
        signal is not known."""
        if self is Status.INTERRUPTED and signum is not None:
            return 128 + int(signum)
        return EXIT_CODES.get(self, 4)


EXIT_CODES = {Status.OK: 0, Status.UNCONTROLLABLE: 3, Status.FAILED: 4, Status.STOPPED: 4}

TYPED = ("status", "message", "t_end", "metrics")     # the attributes that summary.json records too


@dataclass
class RunSummary:
    """One run's summary. status, message, t_end, metrics and written are what every caller
    reads; record holds everything else summary.json records (the run's identity, numerics,
    parameters, steps, wall_seconds, partial, warnings, ...), in the order it was recorded.

    to_json() is summary.json. layout is the order of its first keys, the typed ones among
    them at their places (begin() takes it from the dict the run starts with); message and
    t_end follow, once the run has ended (t_end not None); then the record's other keys.
    metrics is in summary.json only when the layout names it (a scenario run has metrics, an
    SSP run none). written (the output folder was committed) is not in summary.json.

    summary["key"], summary.get("key") and "key" in summary read the same values as the
    attributes and the record (written too): kept deliberately for code that treats a summary
    as the record it is (the tests, the report's pages, an extra_metrics callback); code in
    cosim/ reads the attributes."""
    status: Status = Status.RUNNING
    message: str = ""
    t_end: float | None = None              # None: not run yet
    metrics: dict = field(default_factory=dict)
    written: bool = False
    record: dict = field(default_factory=dict)
    layout: tuple = field(default=(), repr=False)

    @classmethod
    def begin(cls, head: dict) -> RunSummary:
        """A summary from summary.json's first keys as a run records them before it starts
        (status and metrics among them at their places, if they are to be recorded)."""
        typed = {k: head[k] for k in TYPED if k in head}
        if "status" in typed:
            typed["status"] = Status(typed["status"])
        return cls(**typed, record={k: v for k, v in head.items() if k not in TYPED}, layout=tuple(head))

    @property
    def ok(self) -> bool:
        return self.status is Status.OK

    def to_json(self) -> dict:
        """summary.json: plain values (the status as its string); non-finite floats are left to
        the writer (cosim/runner/outputs.py write_json, strict JSON)."""
        typed = {"status": self.status.value, "message": self.message, "t_end": self.t_end,
                 "metrics": self.metrics}
        out = {}
        for key in self.layout:
            if key in typed:
                out[key] = typed[key]
            elif key in self.record:
                out[key] = self.record[key]
        if self.t_end is not None:
            for key in ("message", "t_end"):
                out.setdefault(key, typed[key])
        for key, value in self.record.items():
            out.setdefault(key, value)
        return out

    # -- read access by key (see the class docstring) -------------------------------------
    def __getitem__(self, key: str):
        if key in TYPED or key == "written":
            return getattr(self, key)
        return self.record[key]

    def get(self, key: str, default=None):
        try:
            return self[key]
        except KeyError:
            return default

    def __contains__(self, key: str) -> bool:
        return key in TYPED or key == "written" or key in self.record
