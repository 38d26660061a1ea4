"""Errors of a co-simulation: bad input, a run stopped on purpose, an FMU that refused a call."""


class UserError(Exception):
    """Bad input, reported as one line naming the file, the field and the fix."""

    def __init__(self, where: str, field: str, problem: str, fix: str = ""):
        self.where, self.field, self.problem, self.fix = where, field, problem, fix
        text = f"{where}: {field}: {problem}"
        super().__init__(text + (f" (fix: {fix})" if fix else ""))

    def __reduce__(self):               # raised in a worker process, it must arrive whole
        return type(self), (self.where, self.field, self.problem, self.fix)


class StopRun(Exception):
    """Raised by an observer to end a run early with a status of its own choosing
    (for example 'uncontrollable'); the results observed so far are kept."""

    def __init__(self, status: str, message: str):
        self.status, self.message = status, message
        super().__init__(message)

    def __reduce__(self):
        return type(self), (self.status, self.message)


class FmuCallFailed(Exception):
    """An FMI call returned fmi2Discard or worse; args: (instance name, function, status)."""
