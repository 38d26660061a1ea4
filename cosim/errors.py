"""User-facing errors: one line naming the file, the field and the fix."""


class UserError(Exception):
    def __init__(self, where: str, field: str, problem: str, fix: str = ""):
        self.where, self.field, self.problem, self.fix = where, field, problem, fix
        text = f"{where}: {field}: {problem}"
        super().__init__(text + (f" (fix: {fix})" if fix else ""))


class RunDiverged(Exception):
    """The run left the controllable range or produced non-finite values."""
