"""The numerics of a scenario checked as a whole: the step within the stable limit, the output
interval no shorter than the step (check_numerics), the flags of the command line
(set_numerics), and the size of the run before it starts (estimate, check_size). A problem is
blamed on the file or flag that set the value (Scenario.origin)."""
from __future__ import annotations

from pathlib import Path

from nms_models.lti import MAX_STEP

from ...master import UserError
from ...runner import limits
from .values import set_scenario_key

DEFAULT_STEP = 1e-3
# Largest macro step with which dlc_80 still runs stable and unclipped (measured,
# docs/numerics.md): the contact + wheel + rack coupling across FMUs (interpretation H3).
# A limit of the coupled system: each FMU alone takes a longer step in internal substeps, so it
# is enforced here and, for an exported SSP, by cosim simulate (maxStableStep in the SSD).
MAX_STABLE_STEP = MAX_STEP
COLUMNS_ESTIMATE = 40           # recorded columns: our FMUs have 27; room for a swapped vehicle (runner/limits.py)


def set_numerics(sc, step: float | None = None, output_interval: float | None = None,
                 allow_large: bool = False):
    """--step, --output-interval and --allow-large of the command line, checked like the file's
    values; then the size of the run (check_size)."""
    sc.numerics.allow_large = allow_large
    if step is not None:
        set_scenario_key(sc, "step", step, "--step", "step", Path.cwd())
    if output_interval is not None:
        set_scenario_key(sc, "output_interval", output_interval, "--output-interval", "output_interval", Path.cwd())
    check_numerics(sc)
    check_size(sc)


def estimate(sc) -> dict:
    """The size of a run before it starts: macro steps, recorded rows, bytes in memory (the
    recorded series) and on disk (results.csv)."""
    return _assess(sc).size


def _assess(sc) -> limits.Assessment:
    n = sc.numerics
    return limits.assess(sc.experiment.duration, n.step, n.output_interval, COLUMNS_ESTIMATE, n.allow_large)


def check_size(sc):
    """Refuse an absurd run before it starts, with its numbers and the flag that overrides."""
    verdict, n = _assess(sc), sc.numerics
    if not verdict.countable:
        raise UserError(sc.origin.get("duration", str(sc.file)), "scenario.duration",
                        f"{verdict.size['steps']:.3g} macro steps cannot be counted exactly", "shorten the duration")
    if verdict.problems:
        culprit = "step" if n.step < limits.MIN_STEP else "duration"
        raise UserError(sc.origin.get(culprit, str(sc.file)), f"scenario.{culprit}",
                        f"run too large: {'; '.join(verdict.problems)} (duration {sc.experiment.duration:g} s, "
                        f"step {n.step:g} s, output interval {n.output_interval:g} s)",
                        "shorten the duration, lengthen the step or the output interval, "
                        "or pass --allow-large to cosim run")


def check_numerics(sc):
    """The step within the stable limit, the output interval no shorter than the step; a
    problem blamed on the file or flag that set the value (sc.origin)."""
    n = sc.numerics

    def blame(key):
        where = sc.origin.get(key, str(sc.file))
        return where, (key if where in ("--step", "--output-interval") else f"scenario.{key}")
    if n.step > MAX_STABLE_STEP + 1e-12:
        raise UserError(*blame("step"), f"macro step {n.step:g} s exceeds the largest stable step "
                        f"{MAX_STABLE_STEP:g} s of this system (interpretation H3, docs/numerics.md)",
                        f"use a step <= {MAX_STABLE_STEP:g} s")
    if n.output_interval < n.step - 1e-12:
        key = "output_interval" if sc.origin.get("output_interval", str(sc.file)) != str(sc.file) else "step"
        raise UserError(*blame(key), f"output interval {n.output_interval:g} s is shorter than the macro step "
                        f"{n.step:g} s", "give an output interval >= the step")
