"""Scenarios as data: a TOML file -> a Scenario of four separate parts.

    Experiment      what is done and measured: road, inputs, duration, amplitude window
    ParameterValues the FMU parameter values per instance, and the driver's plant copy (D8)
    Numerics        macro step, output interval, and the coupling (fixed, documented here)
    CostSettings    the reference run and the co-contraction time factor of the costs (D9)

The file keeps one [scenario] table for all of them:

    [scenario]  name, description, thesis, duration, step, output_interval, road,
                internal_model_copy ("adapted" | "nominal"), cocontraction_time_factor
                ("measured" | number), amplitude_window (s, optional), reference
    [driver] / [steering] / [vehicle]   parameter start values by FMU variable name
    [[input]]   target = "INSTANCE.INPUT" or "front_axle_force" (with path = rack | body | both),
                shape = smooth_step | pulse | sine | table | constant, and the shape's fields

--set INSTANCE.PARAM=VALUE and --set scenario.KEY=VALUE pass the same checks as the file.
Every problem is a UserError naming the file (or --set), the field and the fix.
"""
from __future__ import annotations

import difflib
import math
import re
import tomllib
from dataclasses import asdict, dataclass, field
from pathlib import Path

from nms_models.driver import CHOICES
from nms_models.parameter_sets import PARAMETER_SETS
from nms_models.lti import MAX_STEP
from nms_models.road import NAMED_ROADS, read_csv_points
from nms_models.vehicle import TYRE_MODELS

from ... import resources
from ...master import UserError
from ...runner import limits
from .toml_checks import check_type, read_toml, unknown_key
from .signals import OPTIONAL, SHAPE_FIELDS
from ..system.wiring import INSTANCES

SCENARIO_DIR = resources.SCENARIOS
DEFAULT_STEP = 1e-3
# Largest macro step with which dlc_80 still runs stable and unclipped (measured,
# docs/numerics.md): the contact + wheel + rack coupling across FMUs (interpretation H3).
# The FMUs refuse longer steps themselves.
MAX_STABLE_STEP = MAX_STEP
POSITIVE = {"vx", "m", "Iz", "a", "b", "J_s", "m_r", "r_swr", "i_sw", "e", "J_arm", "T_limit",
            "f_act", "f_butterworth", "tau_visual", "n_visual_stages", "K_cont", "beta_act", "vehicle_length"}
NON_NEGATIVE = {"b_sw", "k_s", "b_s", "b_r", "K_assist", "C_f", "C_r", "u_cc", "u_spin", "T_prev",
                "tau_spin", "tau_gto", "tau_corr", "B_cont", "pac_D", "vehicle_width"}
UNIT_INTERVAL = {"u_cc"}                               # levels from 0 (relaxed) to 1 (full)
ALLOWED = {("driver", k): allowed for k, (_, allowed, _) in CHOICES.items() if allowed} | \
    {("vehicle", "tyre_model"): TYRE_MODELS}             # the String choices of our FMUs
NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+-]{0,99}")   # a scenario name is a folder name: results/NAME

ANALYSES = ("weave", "step_steer", "frequency_response", "steady_state_circle")   # iso_tests.py
COLUMNS_ESTIMATE = 40           # recorded columns: our FMUs have 27; room for a swapped vehicle (runner/limits.py)


@dataclass
class Experiment:
    name: str
    file: Path
    description: str
    thesis: str
    duration: float
    road: str = "straight"
    inputs: list = field(default_factory=list)
    amplitude_window: float | None = None     # measure amplitudes over the last ... s
    analysis: str | None = None               # an ISO steering-feel analysis of the run (iso_tests.py)
    parameter_set: str = "table2"             # the defaults under the file's values (nms_models/parameter_sets.py)


@dataclass
class ParameterValues:
    values: dict = field(default_factory=lambda: {k: {} for k in INSTANCES})
    internal_model_copy: str = "adapted"      # "adapted": the driver knows the plant values set (D8)
    origin: dict = field(default_factory=dict)    # (instance, name) -> the file or --set that set it


@dataclass
class Numerics:
    step: float = DEFAULT_STEP
    output_interval: float = 0.01
    allow_large: bool = False                 # --allow-large: run beyond the size limits
    # The coupling is fixed: recorded in every summary so that a result says how it was made.
    algorithm: str = "fixed-step Jacobi"
    input_extrapolation: str = "linear from the last two samples, inside each FMU (interpretation H1)"
    max_stable_step: float = MAX_STABLE_STEP


@dataclass
class CostSettings:
    reference: str | None = None              # scenario whose costs normalise P, MW, PW (D9)
    cocontraction_time_factor: object = 1.0   # "measured" or a number in [0, 1]


@dataclass
class Scenario:
    experiment: Experiment
    parameters: ParameterValues
    numerics: Numerics
    costs: CostSettings
    overrides: list = field(default_factory=list)
    origin: dict = field(default_factory=dict)     # [scenario] key -> the file or flag that set it

    @property
    def name(self) -> str:
        return self.experiment.name

    @property
    def file(self) -> Path:
        return self.experiment.file

    def describe(self) -> dict:
        """What a summary records of the scenario."""
        return {"file": str(self.file), "experiment": {k: v for k, v in asdict(self.experiment).items()
                                                        if k not in ("file", "inputs")},
                "inputs": [{k: v for k, v in i.items()} for i in self.experiment.inputs],
                "numerics": asdict(self.numerics), "costs": asdict(self.costs), "overrides": list(self.overrides)}


# [scenario] key -> (part, type)
SCENARIO_KEYS = {"name": ("experiment", str), "description": ("experiment", str), "thesis": ("experiment", str),
                 "duration": ("experiment", float), "road": ("experiment", str),
                 "amplitude_window": ("experiment", float), "analysis": ("experiment", str),
                 "parameter_set": ("experiment", str),
                 "step": ("numerics", float), "output_interval": ("numerics", float),
                 "internal_model_copy": ("parameters", str),
                 "reference": ("costs", str), "cocontraction_time_factor": ("costs", (str, float))}
REQUIRED = ("name", "description", "thesis", "duration")


def resolve(name_or_path: str) -> Path:
    """A scenario name from scenarios/ (or scenarios/NAME.toml from any folder) or a path to a TOML file."""
    return resources.find(name_or_path, "scenarios", SCENARIO_DIR)


def load(name_or_path: str) -> Scenario:
    path = resolve(name_or_path)
    where = str(path)
    data = read_toml(path, "scenario")
    for key in data:
        if key not in ("scenario", "input", *INSTANCES):
            unknown_key(where, key, key, ("scenario", "input", *INSTANCES))
    head = data.get("scenario")
    if not isinstance(head, dict):
        raise UserError(where, "[scenario]", "missing table", "add a [scenario] table with name, "
                        "description, thesis and duration")
    for key in REQUIRED:
        if key not in head:
            raise UserError(where, f"scenario.{key}", "missing", f"add {key} to [scenario]")
    sc = Scenario(Experiment(name="", file=path, description="", thesis="", duration=0.0),
                  ParameterValues(), Numerics(), CostSettings())
    for key, value in head.items():
        set_scenario_key(sc, key, value, where, f"scenario.{key}", base=path.parent)
    for inst in INSTANCES:
        table = data.get(inst, {})
        if not isinstance(table, dict):
            raise UserError(where, inst, "must be a table of parameter values", f"write [{inst}]")
        for key, value in table.items():
            set_parameter(sc, inst, key, value, where, f"{inst}.{key}")
    inputs = data.get("input", [])
    if not isinstance(inputs, list):
        raise UserError(where, "input", "must be an array of tables", "write [[input]] entries")
    sc.experiment.inputs = [_check_input(entry, where, f"input[{i}]") for i, entry in enumerate(inputs)]
    check_numerics(sc)
    return sc


def set_scenario_key(sc: Scenario, key: str, value, where: str, fieldname: str, base: Path):
    """One [scenario] key into its part, checked; a road file path is resolved against base."""
    if key not in SCENARIO_KEYS:
        unknown_key(where, fieldname, key, SCENARIO_KEYS)
    part, typ = SCENARIO_KEYS[key]
    value = check_type(value, typ, where, fieldname)
    if key == "name" and not NAME.fullmatch(value):
        raise UserError(where, fieldname, f"{value!r} is not a plain name (it names the folder results/NAME)",
                        "use letters, digits, _ . + - only, starting with a letter or digit")
    if key == "reference" and not resolve(value).is_file():
        raise UserError(where, fieldname, f"no scenario '{value}' to normalise the costs by",
                        "name a scenario from 'cosim list' or a TOML path")
    if key == "duration" and not value > 0:
        raise UserError(where, fieldname, f"must be > 0 s, got {value}", "give a positive duration")
    if key in ("step", "output_interval", "amplitude_window") and not value > 0:
        raise UserError(where, fieldname, f"must be > 0 s, got {value:g}", "give a positive time in s")
    if key == "internal_model_copy" and value not in ("adapted", "nominal"):
        raise UserError(where, fieldname, f"'{value}' is not adapted or nominal",
                        "write internal_model_copy = \"adapted\" or \"nominal\"")
    if key == "cocontraction_time_factor" and (isinstance(value, str) and value != "measured"
                                               or not isinstance(value, str) and not 0 <= value <= 1):
        raise UserError(where, fieldname, f"{value!r} is neither 'measured' nor a number in [0, 1]",
                        "write \"measured\" or a fraction such as 1.0")
    if key == "road":
        value = check_road(value, base, where, fieldname)
    for choice, allowed in (("analysis", ANALYSES), ("parameter_set", tuple(PARAMETER_SETS))):
        if key == choice and value not in allowed:
            close = difflib.get_close_matches(value, allowed, n=1)
            raise UserError(where, fieldname, f"{value!r} is not one of {', '.join(allowed)}",
                            f"did you mean '{close[0]}'?" if close else f"use one of {', '.join(allowed)}")
    if key == "parameter_set":
        apply_parameter_set(sc, value, where, fieldname)
    setattr(getattr(sc, part), key, value)
    sc.origin[key] = where


def apply_parameter_set(sc: Scenario, name: str, where: str, fieldname: str):
    """A named parameter set's values under everything set explicitly: a value the file or a
    --set gave keeps it, the set's previous values are replaced."""
    previous = f"parameter set {sc.experiment.parameter_set}"
    for (inst, key), origin in list(sc.parameters.origin.items()):
        if origin == previous:
            del sc.parameters.values[inst][key], sc.parameters.origin[(inst, key)]
    for inst, values in PARAMETER_SETS[name].values.items():
        for key, value in values.items():
            if (inst, key) not in sc.parameters.origin:
                sc.parameters.values[inst][key] = value
                sc.parameters.origin[(inst, key)] = f"parameter set {name}"


def check_road(value: str, base: Path, where: str, fieldname: str) -> str:
    """A named road, or the path of a readable x,y CSV (relative to base) made absolute."""
    if value in NAMED_ROADS:
        return value
    road_path = (base / value).resolve()
    fix = f"give {', '.join(NAMED_ROADS)} or an x,y CSV path relative to the scenario (docs/scenarios.md)"
    if not road_path.is_file():
        raise UserError(where, fieldname, f"road file not found: {road_path}", fix)
    try:
        read_csv_points(road_path)
    except (ValueError, OSError) as err:
        raise UserError(where, fieldname, f"road file {road_path} {err}", "write a CSV with header x,y and "
                        "one row per point, x increasing (docs/scenarios.md)") from None
    return str(road_path)


def set_parameter(sc: Scenario, inst: str, key: str, value, where: str, fieldname: str, base: Path | None = None):
    if inst == "driver" and key == "road" and isinstance(value, str):
        value = check_road(value, base or sc.file.parent, where, fieldname)
    allowed = ALLOWED.get((inst, key))
    if allowed and isinstance(value, str) and value not in allowed:
        close = difflib.get_close_matches(value, allowed, n=1)
        raise UserError(where, fieldname, f"{value!r} is not one of {', '.join(allowed)}",
                        f"did you mean '{close[0]}'?" if close else f"use one of {', '.join(allowed)}")
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        value = float(value)
        if not math.isfinite(value):
            raise UserError(where, fieldname, f"must be finite, got {value!r}", "give a finite number")
        if key in POSITIVE and not value > 0:
            raise UserError(where, fieldname, f"must be > 0, got {value:g}", "give a physical, positive value")
        if key in NON_NEGATIVE and value < 0:
            raise UserError(where, fieldname, f"must be >= 0, got {value:g}", "give a non-negative value")
        if key in UNIT_INTERVAL and not 0 <= value <= 1:
            raise UserError(where, fieldname, f"must be in [0, 1], got {value:g}", "give a level from 0 to 1")
    elif not isinstance(value, (str, bool)):
        raise UserError(where, fieldname, f"expected a number, boolean or string, got {value!r}",
                        "give a scalar value")
    sc.parameters.values[inst][key] = value
    sc.parameters.origin[(inst, key)] = where


def _check_input(entry, where, fieldname):
    if not isinstance(entry, dict):
        raise UserError(where, fieldname, "must be a table", "write [[input]] with target and shape")
    entry = dict(entry)
    target = entry.pop("target", None)
    shape = entry.pop("shape", None)
    path = entry.pop("path", None)
    calibrate = _check_calibration(entry.pop("target_ay", None), entry.pop("target_measure", None), shape,
                                   where, fieldname)
    if not isinstance(target, str):
        raise UserError(where, f"{fieldname}.target", "missing", 'add target = "INSTANCE.INPUT" or "front_axle_force"')
    if target == "front_axle_force":
        if path not in ("rack", "body", "both"):
            raise UserError(where, f"{fieldname}.path", f"{path!r} is not rack, body or both",
                            'add path = "rack" (interpretation D4), "body" or "both"')
    else:
        inst, _, port = target.partition(".")
        if inst not in INSTANCES or not port:
            raise UserError(where, f"{fieldname}.target", f"'{target}' is not INSTANCE.INPUT",
                            f"use one of {', '.join(INSTANCES)} followed by an input name")
        if path is not None:
            raise UserError(where, f"{fieldname}.path", "only front_axle_force takes a path", "remove path")
    if shape not in SHAPE_FIELDS:
        raise UserError(where, f"{fieldname}.shape", f"unknown shape {shape!r}", f"use one of {', '.join(SHAPE_FIELDS)}")
    fields = {}
    for key, value in entry.items():
        if key not in SHAPE_FIELDS[shape]:
            unknown_key(where, f"{fieldname}.{key}", key, SHAPE_FIELDS[shape])
        fields[key] = check_type(value, SHAPE_FIELDS[shape][key], where, f"{fieldname}.{key}")
    for key in SHAPE_FIELDS[shape]:
        if key not in fields and key not in OPTIONAL:
            raise UserError(where, f"{fieldname}.{key}", "missing", f"add {key} for shape {shape}")
    for key in ("duration", "edge", "frequency", "taper", "f_start", "f_stop"):
        if key in fields and fields[key] <= 0:
            raise UserError(where, f"{fieldname}.{key}", f"must be > 0, got {fields[key]}", "give a positive value")
    if shape == "table":
        for key in ("time", "value"):
            for j, x in enumerate(fields[key]):
                check_type(x, float, where, f"{fieldname}.{key}[{j}]")
        if len(fields["time"]) != len(fields["value"]) or len(fields["time"]) < 2:
            raise UserError(where, f"{fieldname}.time", "time and value need the same length >= 2", "fix the table")
        if any(b <= a for a, b in zip(fields["time"], fields["time"][1:])):
            raise UserError(where, f"{fieldname}.time", "must increase strictly", "list the times in increasing order")
    if shape == "sweep" and not (fields["stop"] > fields["start"] and fields["f_stop"] > fields["f_start"]):
        raise UserError(where, f"{fieldname}.stop", "a sweep needs stop > start and f_stop > f_start",
                        "give the sweep's times and frequencies in increasing order")
    spec = {"target": target, "path": path, "shape": shape, "fields": fields}
    if calibrate:
        spec["calibrate"] = calibrate
    return spec


MEASURES = ("peak", "final")      # of ay: max |ay| over the amplitude window, or its mean over the last second


def _check_calibration(target_ay, measure, shape, where, fieldname):
    """target_ay (m/s2) and target_measure of an input whose amplitude the run finds (run.py)."""
    if target_ay is None:
        if measure is not None:
            raise UserError(where, f"{fieldname}.target_measure", "without target_ay", "add target_ay (m/s2) or remove it")
        return None
    target_ay = check_type(target_ay, float, where, f"{fieldname}.target_ay")
    if not target_ay > 0:
        raise UserError(where, f"{fieldname}.target_ay", f"must be > 0 m/s2, got {target_ay}", "give e.g. 1.96133 (0.2 g)")
    if measure not in MEASURES:
        raise UserError(where, f"{fieldname}.target_measure", f"{measure!r} is not one of {', '.join(MEASURES)}",
                        'write target_measure = "peak" (max |ay| in the amplitude window) or "final" (steady ay)')
    if "amplitude" not in SHAPE_FIELDS.get(shape, {}):
        raise UserError(where, f"{fieldname}.target_ay", f"shape {shape!r} has no amplitude to find",
                        "use a shape with an amplitude (sine, sweep, smooth_step, pulse, constant)")
    return {"ay": target_ay, "measure": measure}


def apply_overrides(sc: Scenario, sets: list[str]):
    """--set INSTANCE.PARAM=VALUE or scenario.KEY=VALUE (VALUE as a TOML literal, else a string)."""
    for item in sets:
        if not isinstance(item, str):
            raise UserError("--set", repr(item), "expected INSTANCE.PARAM=VALUE as text", 'e.g. "driver.u_cc=0.5"')
        lhs, eq, rhs = item.partition("=")
        inst, _, key = lhs.strip().partition(".")
        if not eq or inst not in (*INSTANCES, "scenario") or not key:
            raise UserError("--set", item, "expected INSTANCE.PARAM=VALUE",
                            f"e.g. --set driver.u_cc=0.5 (instances: {', '.join(INSTANCES)}, or scenario)")
        try:
            value = tomllib.loads(f"v = {rhs.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            value = rhs.strip()
        if inst == "scenario":
            if key == "name":
                unknown_key("--set", lhs.strip(), key, set(SCENARIO_KEYS) - {"name"})
            set_scenario_key(sc, key, value, "--set", lhs.strip(), base=Path.cwd())
        else:
            set_parameter(sc, inst, key, value, "--set", lhs.strip(), base=Path.cwd())
        sc.overrides.append(item)
    check_numerics(sc)


def set_numerics(sc: Scenario, step: float | None = None, output_interval: float | None = None,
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


def estimate(sc: Scenario) -> dict:
    """The size of a run before it starts: macro steps, recorded rows, bytes in memory (the
    recorded series) and on disk (results.csv)."""
    n = sc.numerics
    return limits.estimate(sc.experiment.duration, n.step, n.output_interval, COLUMNS_ESTIMATE)


def check_size(sc: Scenario):
    """Refuse an absurd run before it starts, with its numbers and the flag that overrides."""
    e, n = estimate(sc), sc.numerics
    if e["steps"] > limits.COUNTABLE_STEPS:
        raise UserError(sc.origin.get("duration", str(sc.file)), "scenario.duration",
                        f"{e['steps']:.3g} macro steps cannot be counted exactly", "shorten the duration")
    problems = [] if n.allow_large else limits.problems(e, n.step)
    if problems:
        culprit = "step" if n.step < limits.MIN_STEP else "duration"
        raise UserError(sc.origin.get(culprit, str(sc.file)), f"scenario.{culprit}",
                        f"run too large: {'; '.join(problems)} (duration {sc.experiment.duration:g} s, "
                        f"step {n.step:g} s, output interval {n.output_interval:g} s)",
                        "shorten the duration, lengthen the step or the output interval, "
                        "or pass --allow-large to cosim run")


def check_numerics(sc: Scenario):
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


def list_scenarios():
    """([(name, thesis, description)], [UserError of an unreadable file]) of scenarios/."""
    if not SCENARIO_DIR.is_dir():
        raise UserError("cosim list", "scenarios", f"no scenario folder at {SCENARIO_DIR}",
                        "reinstall nms-cosim: pip install --force-reinstall a wheel, or pip install -e . in a clone")
    out, problems = [], []
    for path in sorted(SCENARIO_DIR.glob("*.toml")):
        try:
            head = read_toml(path, "scenario").get("scenario")
            if not isinstance(head, dict):
                raise UserError(str(path), "[scenario]", "missing table", "add a [scenario] table")
            out.append((path.stem, str(head.get("thesis", "")), str(head.get("description", ""))))
        except UserError as err:
            problems.append(err)
    return out, problems
