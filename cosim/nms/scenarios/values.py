"""One value of a scenario into its part, checked the same from the file and from --set:
a [scenario] key (set_scenario_key), a parameter start value (set_parameter, its bounds from
the parameter table nms_models/parameters.py), a named parameter set, a road."""
from __future__ import annotations

import difflib
import math
from pathlib import Path

from nms_models.driver import CHOICES, INTERNAL_COPY
from nms_models.steering import STEERING_MODELS, BoostCurveError, read_boost_table
from nms_models.parameter_sets import PARAMETER_SETS
from nms_models.parameters import BY_NAME, VEHICLE
from nms_models.road import NAMED_ROADS, read_csv_points
from nms_models.vehicle import TYRE_MODELS

from ...master import UserError
from .listing import SCENARIO_DIR, resolve
from .toml_checks import MAX_TEXT_BYTES, check_type, unknown_key

# [scenario] key -> (part, type)
SCENARIO_KEYS = {"name": ("experiment", str), "description": ("experiment", str), "thesis": ("experiment", str),
                 "duration": ("experiment", float), "road": ("experiment", str),
                 "amplitude_window": ("experiment", float), "analysis": ("experiment", str),
                 "parameter_set": ("experiment", str),
                 "step": ("numerics", float), "output_interval": ("numerics", float),
                 "internal_model_copy": ("parameters", str),
                 "reference": ("costs", str), "cocontraction_time_factor": ("costs", (str, float))}
REQUIRED = ("name", "description", "thesis", "duration")
MAX_NAME_BYTES = 255          # a scenario name is a folder name, results/NAME: a file system's limit


def name_problem(name: str) -> str | None:
    """Why `name` cannot be the folder results/NAME, or None: letters of any script, digits,
    punctuation and inner spaces are fine; refused are path separators, NUL and every other
    control or format character, "." and ".." and a leading "." (hidden) or "-" (an option),
    white space at either end, and more than MAX_NAME_BYTES bytes in UTF-8."""
    if not name:
        return "is empty"
    if "/" in name or "\\" in name:
        return "holds a path separator"
    bad = next((ch for ch in name if not (ch.isprintable() or ch == " ")), None)
    if bad is not None:
        return f"holds the unprintable character U+{ord(bad):04X}"
    if name[0] in ".-":
        return f"starts with '{name[0]}'"
    if name != name.strip():
        return "starts or ends with white space"
    if len(name.encode("utf-8")) > MAX_NAME_BYTES:
        return f"is {len(name.encode('utf-8'))} bytes in UTF-8, more than a folder name's {MAX_NAME_BYTES}"
    return None


ANALYSES = ("weave", "step_steer", "frequency_response", "steady_state_circle")   # iso_tests.py
ALLOWED = {("driver", k): allowed for k, (_, allowed, _) in CHOICES.items() if allowed} | \
    {("vehicle", "tyre_model"): TYRE_MODELS, ("steering", "steering_model"): STEERING_MODELS}   # our FMUs' choices


def _one_of(value, allowed, where, fieldname):
    if value not in allowed:
        close = difflib.get_close_matches(value, allowed, n=1)
        raise UserError(where, fieldname, f"{value!r} is not one of {', '.join(allowed)}",
                        f"did you mean '{close[0]}'?" if close else f"use one of {', '.join(allowed)}")


def set_scenario_key(sc, key: str, value, where: str, fieldname: str, base: Path):
    """One [scenario] key into its part, checked; a road file path is resolved against base."""
    if key not in SCENARIO_KEYS:
        unknown_key(where, fieldname, key, SCENARIO_KEYS)
    part, typ = SCENARIO_KEYS[key]
    value = check_type(value, typ, where, fieldname)
    if key == "name" and name_problem(value):
        raise UserError(where, fieldname, f"{value!r} is not a plain name: it {name_problem(value)} (it names "
                        "the folder results/NAME)", "use letters (of any script), digits, spaces and punctuation "
                        "but no / or \\, not starting with . or -, at most 255 bytes")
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
    if key == "analysis":
        _one_of(value, ANALYSES, where, fieldname)
    if key == "parameter_set":
        _one_of(value, tuple(PARAMETER_SETS), where, fieldname)
        apply_parameter_set(sc, value, where, fieldname)
    setattr(getattr(sc, part), key, value)
    sc.origin[key] = where


def apply_parameter_set(sc, name: str, where: str, fieldname: str):
    """A named parameter set's values under everything set explicitly: a value the file or a
    --set gave keeps it, the set's previous values are replaced."""
    previous = f"parameter set {sc.experiment.parameter_set}"
    for (inst, key), origin in list(sc.parameters.origin.items()):
        if origin == previous:
            del sc.parameters.values[inst][key], sc.parameters.origin[(inst, key)]
    for inst, values in PARAMETER_SETS[name].values.items():
        for key, value in values.items():
            if (inst, key) not in sc.parameters.origin:
                if (inst, key) == ("steering", "boost_curve"):
                    value = str(SCENARIO_DIR / value)          # a set's curve is a file of scenarios/
                sc.parameters.values[inst][key] = value
                sc.parameters.origin[(inst, key)] = f"parameter set {name}"


def check_road(value: str, base: Path, where: str, fieldname: str) -> str:
    """A named road, or the path of a readable x,y CSV (relative to base) made absolute."""
    if value in NAMED_ROADS:
        return value
    road_path = (base / value).resolve()
    fix = f"give {', '.join(NAMED_ROADS)} or an x,y CSV path relative to the scenario (docs/scenarios.md)"
    if not road_path.is_file():
        why = "not found" if not road_path.exists() else \
            "is a folder, not a file" if road_path.is_dir() else "is not a regular file (a FIFO, socket or device)"
        raise UserError(where, fieldname, f"road file {why}: {road_path}", fix)
    if road_path.stat().st_size > MAX_TEXT_BYTES:
        raise UserError(where, fieldname, f"road file {road_path} is {road_path.stat().st_size / 2**20:.0f} MiB, more "
                        f"than the {MAX_TEXT_BYTES // 2**20} MiB a text file of cosim may have", fix)
    try:
        read_csv_points(road_path)
    except (ValueError, OSError) as err:
        raise UserError(where, fieldname, f"road file {road_path} {err}", "write a CSV with header x,y and "
                        "one row per point, x increasing (docs/scenarios.md)") from None
    return str(road_path)


def check_boost_curve(value: str, base: Path, where: str, fieldname: str) -> str:
    """The path of a readable boost-curve CSV (relative to base, nms_models/steering.py) made absolute."""
    path = (base / value).resolve()
    fix = "give the path of a boost-curve CSV relative to the scenario (docs/scenarios.md)"
    if not path.is_file():
        raise UserError(where, fieldname, f"boost-curve file {'is not a regular file' if path.exists() else 'not found'}"
                        f": {path}", fix)
    if path.stat().st_size > MAX_TEXT_BYTES:
        raise UserError(where, fieldname, f"boost-curve file {path} is larger than "
                        f"{MAX_TEXT_BYTES // 2**20} MiB", fix)
    try:
        read_boost_table(path)
    except BoostCurveError as err:
        raise UserError(where, fieldname, f"boost-curve file {path}, {err.where}: {err.problem}", err.fix) from None
    except OSError as err:
        raise UserError(where, fieldname, f"boost-curve file {path} cannot be read ({err.strerror})", fix) from None
    return str(path)


def check_boost_curve_speed(sc):
    """The boost curve of an EPS scenario covers the vehicle's speed (a one-column curve: any)."""
    steering = sc.parameters.values.get("steering", {})
    path = steering.get("boost_curve")
    if steering.get("steering_model") != "eps" or not path:
        return
    table = read_boost_table(path)
    kmh = 3.6 * float(sc.parameters.values.get("vehicle", {}).get("vx", VEHICLE["vx"].value))
    speeds = table.speeds_kmh
    if len(speeds) > 1 and not speeds[0] - 1e-9 <= kmh <= speeds[-1] + 1e-9:
        origin = sc.parameters.origin.get(("steering", "boost_curve"), str(sc.file))
        raise UserError(origin, "steering.boost_curve", f"the boost curve {path} covers {speeds[0]:g}-{speeds[-1]:g} "
                        f"km/h, not the vehicle's {kmh:g} km/h", "add a speed column covering the vehicle speed "
                        "(the assist is interpolated between columns, never extrapolated)")


def set_parameter(sc, inst: str, key: str, value, where: str, fieldname: str, base: Path | None = None):
    """One start value of an FMU parameter: a choice among its allowed strings, a finite number
    within the bounds of the parameter table, a boolean or a string."""
    if inst == "driver" and key == "road" and isinstance(value, str):
        value = check_road(value, base or sc.file.parent, where, fieldname)
    if inst == "steering" and key == "boost_curve" and isinstance(value, str) and value:
        value = check_boost_curve(value, base or sc.file.parent, where, fieldname)
    allowed = ALLOWED.get((inst, key))
    if allowed and isinstance(value, str):
        _one_of(value, allowed, where, fieldname)
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        value = float(value)
        if not math.isfinite(value):
            raise UserError(where, fieldname, f"must be finite, got {value!r}", "give a finite number")
        check_bounds(key, value, where, fieldname)
    elif not isinstance(value, (str, bool)):
        raise UserError(where, fieldname, f"expected a number, boolean or string, got {value!r}",
                        "give a scalar value")
    sc.parameters.values[inst][key] = value
    sc.parameters.origin[(inst, key)] = where


def check_bounds(key: str, value: float, where: str, fieldname: str):
    """A number against the min / max of its parameter in nms_models/parameters.py (none: any),
    the driver's im_* copies against their plant parameter's: refused naming the range and its
    unit. The range is the plausible one within physics (interpretations C9, C10)."""
    p = BY_NAME.get(key) or INTERNAL_COPY.get(key)
    if p is None or p.admits(value):
        return
    if (p.min, p.max) == (0, 1):
        raise UserError(where, fieldname, f"must be in [0, 1], got {value:g}", "give a level from 0 to 1")
    unit = "" if p.unit == "1" else f" {p.unit}"
    raise UserError(where, fieldname, f"must be in {p.range_text()}{unit}, got {value:g}",
                    f"give a value from {p.min:g} to {p.max:g}{unit} (outside it lies no car, steering system "
                    "or driver: docs/interpretations.md C10)")
