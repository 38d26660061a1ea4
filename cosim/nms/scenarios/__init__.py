"""Scenarios as data (docs/scenarios.md): a TOML file -> a Scenario of four separate parts.

    model.py       Experiment, ParameterValues, Numerics, CostSettings, Scenario;
                   Scenario.load(name_or_path, overrides, step, output_interval, allow_large)
    reading.py     the file's tables into the parts
    values.py      one [scenario] key or parameter value, checked (bounds from nms_models/parameters.py)
    inputs.py      the [[input]] entries and their calibration
    overrides.py   --set INSTANCE.PARAM=VALUE and --set scenario.KEY=VALUE
    numerics.py    the step, the output interval and the size of the run
    listing.py     where scenario files are (resolve) and cosim list
    toml_checks.py reading user TOML (the input shapes as time functions: nms_models/signals.py)

Every problem is a UserError naming the file (or --set, --step, ...), the field and the fix.
"""
from .listing import SCENARIO_DIR, list_scenarios, resolve
from .model import CostSettings, Experiment, Numerics, ParameterValues, Scenario
from .numerics import DEFAULT_STEP, MAX_STABLE_STEP, check_numerics, check_size, estimate, set_numerics
from .overrides import apply_overrides
from .values import SCENARIO_KEYS, check_road, set_parameter, set_scenario_key

read = Scenario.read

__all__ = ["SCENARIO_DIR", "list_scenarios", "resolve", "CostSettings", "Experiment", "Numerics", "ParameterValues",
           "Scenario", "read", "DEFAULT_STEP", "MAX_STABLE_STEP", "check_numerics", "check_size",
           "estimate", "set_numerics", "apply_overrides", "SCENARIO_KEYS", "check_road", "set_parameter",
           "set_scenario_key"]
