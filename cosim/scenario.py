"""Scenarios as data: a TOML file -> a validated Scenario (system, parameters, inputs).

    [scenario]  name, description, thesis, duration, step, output_interval, road,
                internal_model_copy ("adapted" | "nominal"), cocontraction_time_factor
                ("measured" | number), amplitude_window (s, optional)
    [driver] / [steering] / [vehicle]   parameter start values by FMU variable name
    [[input]]   target = "INSTANCE.INPUT" or "front_axle_force" (with path = rack | body | both),
                shape = smooth_step | pulse | sine | table | constant, and the shape's fields

Every problem is a UserError naming the file, the field and the fix.
"""
from __future__ import annotations

import difflib
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from nms_models import parameters as P

from .errors import UserError
from .manipulators import OPTIONAL, SHAPE_FIELDS, Manipulator, make_shape
from .system import Instance, Port, SystemStructure, VEHICLE_INPUTS, VEHICLE_OUTPUTS

ROOT = Path(__file__).resolve().parent.parent
SCENARIO_DIR = ROOT / "scenarios"
INSTANCES = ("driver", "steering", "vehicle")
FMU_OF = {"driver": "DriverNMS.fmu", "steering": "SteeringSystem.fmu", "vehicle": "VehicleBicycle.fmu"}

SCENARIO_KEYS = {"name": str, "description": str, "thesis": str, "duration": float, "step": float,
                 "output_interval": float, "road": str, "internal_model_copy": str,
                 "cocontraction_time_factor": (str, float), "amplitude_window": float,
                 "reference": str}
REQUIRED = ("name", "description", "thesis", "duration")
POSITIVE = {"vx", "m", "Iz", "a", "b", "J_s", "m_r", "r_swr", "i_sw", "e", "J_arm", "T_limit",
            "f_act", "f_butterworth", "tau_visual", "n_visual_stages", "K_cont", "beta_act"}
NON_NEGATIVE = {"b_sw", "k_s", "b_s", "b_r", "K_assist", "C_f", "C_r", "u_cc", "u_spin", "T_prev",
                "tau_spin", "tau_gto", "tau_corr", "B_cont", "pac_D", "vehicle_width"}
DEFAULT_STEP = 1e-3
# Largest macro step with which dlc_80 still runs stable and unclipped (measured,
# docs/numerics.md): the contact + wheel + rack coupling across FMUs (SPEC H3).
MAX_STABLE_STEP = 4e-3


@dataclass
class Scenario:
    name: str
    file: Path
    description: str
    thesis: str
    duration: float
    step: float = DEFAULT_STEP
    output_interval: float = 0.01
    road: str = "straight"
    internal_model_copy: str = "adapted"
    cocontraction_time_factor: object = 1.0
    amplitude_window: float | None = None
    reference: str | None = None      # scenario whose costs normalise P, MW, PW (SPEC D9)
    parameters: dict = field(default_factory=lambda: {k: {} for k in INSTANCES})
    inputs: list = field(default_factory=list)


def _type_name(t):
    return " or ".join(x.__name__ for x in t) if isinstance(t, tuple) else t.__name__


def _check_type(value, expected, where, fieldname):
    types = expected if isinstance(expected, tuple) else (expected,)
    if float in types and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if not isinstance(value, types) or isinstance(value, bool) and bool not in types:
        raise UserError(where, fieldname, f"expected {_type_name(expected)}, got {value!r}",
                        f"write a {_type_name(expected)}")
    return value


def _unknown(where, fieldname, key, allowed):
    close = difflib.get_close_matches(key, list(allowed), n=1)
    raise UserError(where, fieldname, f"unknown key '{key}'",
                    f"did you mean '{close[0]}'?" if close else f"allowed: {', '.join(sorted(allowed))}")


def resolve(name_or_path: str) -> Path:
    """A scenario name from scenarios/ or a path to a TOML file."""
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        return p
    return SCENARIO_DIR / f"{name_or_path}.toml"


def read_toml(path: Path, what: str) -> dict:
    if not path.is_file():
        raise UserError(str(path), what, "file not found", "give an existing file or a name from 'cosim list'")
    try:
        return tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as err:
        raise UserError(str(path), "TOML", f"malformed: {err}", "fix the TOML syntax") from None


def load(name_or_path: str) -> Scenario:
    path = resolve(name_or_path)
    where = str(path)
    data = read_toml(path, "scenario")
    for key in data:
        if key not in ("scenario", "input", *INSTANCES):
            _unknown(where, key, key, ("scenario", "input", *INSTANCES))
    head = data.get("scenario")
    if not isinstance(head, dict):
        raise UserError(where, "[scenario]", "missing table", "add a [scenario] table with name, "
                        "description, thesis and duration")
    values = {}
    for key, value in head.items():
        if key not in SCENARIO_KEYS:
            _unknown(where, f"scenario.{key}", key, SCENARIO_KEYS)
        values[key] = _check_type(value, SCENARIO_KEYS[key], where, f"scenario.{key}")
    for key in REQUIRED:
        if key not in values:
            raise UserError(where, f"scenario.{key}", "missing", f"add {key} to [scenario]")
    sc = Scenario(file=path, **values)
    if sc.duration <= 0:
        raise UserError(where, "scenario.duration", f"must be > 0 s, got {sc.duration}", "give a positive duration")
    if sc.internal_model_copy not in ("adapted", "nominal"):
        raise UserError(where, "scenario.internal_model_copy", f"'{sc.internal_model_copy}' is not adapted or nominal",
                        "write internal_model_copy = \"adapted\" or \"nominal\"")
    ctf = sc.cocontraction_time_factor
    if isinstance(ctf, str) and ctf != "measured" or not isinstance(ctf, str) and not 0 <= ctf <= 1:
        raise UserError(where, "scenario.cocontraction_time_factor", f"{ctf!r} is neither 'measured' "
                        "nor a number in [0, 1]", "write \"measured\" or a fraction such as 1.0")
    if sc.road not in ("iso3888_1", "straight"):
        road_path = (path.parent / sc.road).resolve()
        if not road_path.is_file():
            raise UserError(where, "scenario.road", f"road file not found: {road_path}",
                            "give iso3888_1, straight or an x,y CSV path relative to the scenario")
        sc.road = str(road_path)
    for inst in INSTANCES:
        table = data.get(inst, {})
        if not isinstance(table, dict):
            raise UserError(where, inst, "must be a table of parameter values", f"write [{inst}]")
        for key, value in table.items():
            set_parameter(sc, inst, key, value, where, f"{inst}.{key}")
    inputs = data.get("input", [])
    if not isinstance(inputs, list):
        raise UserError(where, "input", "must be an array of tables", "write [[input]] entries")
    sc.inputs = [_check_input(entry, where, f"input[{i}]") for i, entry in enumerate(inputs)]
    return sc


def set_parameter(sc: Scenario, inst: str, key: str, value, where: str, fieldname: str):
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        value = float(value)
        if key in POSITIVE and not value > 0:
            raise UserError(where, fieldname, f"must be > 0, got {value:g}", "give a physical, positive value")
        if key in NON_NEGATIVE and value < 0:
            raise UserError(where, fieldname, f"must be >= 0, got {value:g}", "give a non-negative value")
    elif not isinstance(value, (str, bool)):
        raise UserError(where, fieldname, f"expected a number, boolean or string, got {value!r}",
                        "give a scalar value")
    sc.parameters[inst][key] = value


def _check_input(entry, where, fieldname):
    if not isinstance(entry, dict):
        raise UserError(where, fieldname, "must be a table", "write [[input]] with target and shape")
    entry = dict(entry)
    target = entry.pop("target", None)
    shape = entry.pop("shape", None)
    path = entry.pop("path", None)
    if not isinstance(target, str):
        raise UserError(where, f"{fieldname}.target", "missing", 'add target = "INSTANCE.INPUT" or "front_axle_force"')
    if target == "front_axle_force":
        if path not in ("rack", "body", "both"):
            raise UserError(where, f"{fieldname}.path", f"{path!r} is not rack, body or both",
                            'add path = "rack" (SPEC D4), "body" or "both"')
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
            _unknown(where, f"{fieldname}.{key}", key, SHAPE_FIELDS[shape])
        fields[key] = _check_type(value, SHAPE_FIELDS[shape][key], where, f"{fieldname}.{key}")
    for key in SHAPE_FIELDS[shape]:
        if key not in fields and key not in OPTIONAL:
            raise UserError(where, f"{fieldname}.{key}", "missing", f"add {key} for shape {shape}")
    for key in ("duration", "edge", "frequency"):
        if key in fields and fields[key] <= 0:
            raise UserError(where, f"{fieldname}.{key}", f"must be > 0, got {fields[key]}", "give a positive value")
    if shape == "table" and (len(fields["time"]) != len(fields["value"]) or len(fields["time"]) < 2):
        raise UserError(where, f"{fieldname}.time", "time and value need the same length >= 2", "fix the table")
    return {"target": target, "path": path, "shape": shape, "fields": fields}


def apply_overrides(sc: Scenario, sets: list[str]):
    """--set INSTANCE.PARAM=VALUE or scenario.KEY=VALUE (VALUE as a TOML literal, else a string)."""
    for item in sets:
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
            if key not in SCENARIO_KEYS or key == "name":
                _unknown("--set", lhs.strip(), key, set(SCENARIO_KEYS) - {"name"})
            setattr(sc, key, _check_type(value, SCENARIO_KEYS[key], "--set", lhs.strip()))
        else:
            set_parameter(sc, inst, key, value, "--set", lhs.strip())


def check_step(sc: Scenario, step: float | None):
    h = sc.step if step is None else step
    where, field = ("--step", "step") if step is not None else (str(sc.file), "scenario.step")
    if not h > 0:
        raise UserError(where, field, f"macro step must be > 0 s, got {h:g}", "give e.g. a step of 0.001 s")
    if h > MAX_STABLE_STEP + 1e-12:
        raise UserError(where, field, f"macro step {h:g} s exceeds the largest stable step "
                        f"{MAX_STABLE_STEP:g} s of this system (SPEC H3, docs/numerics.md)",
                        f"use a step <= {MAX_STABLE_STEP:g} s")
    if sc.output_interval < h - 1e-12:
        raise UserError(str(sc.file), "scenario.output_interval", f"{sc.output_interval:g} s is shorter "
                        f"than the macro step {h:g} s", "give an output interval >= the step")
    return h


def load_vehicle_swap(path_str: str) -> Instance:
    """--vehicle FILE: [vehicle] fmu, [vehicle.ports], [vehicle.parameters]."""
    path = Path(path_str)
    where = str(path)
    data = read_toml(path, "--vehicle")
    for key in data:
        if key != "vehicle":
            _unknown(where, key, key, ("vehicle",))
    v = data.get("vehicle")
    if not isinstance(v, dict) or not isinstance(v.get("fmu"), str):
        raise UserError(where, "vehicle.fmu", "missing", 'add [vehicle] fmu = "path/to/vehicle.fmu"')
    for key in v:
        if key not in ("fmu", "ports", "parameters"):
            _unknown(where, f"vehicle.{key}", key, ("fmu", "ports", "parameters"))
    ports = {}
    for canon, spec in v.get("ports", {}).items():
        fieldname = f"vehicle.ports.{canon}"
        if canon not in VEHICLE_INPUTS + VEHICLE_OUTPUTS:
            _unknown(where, fieldname, canon, VEHICLE_INPUTS + VEHICLE_OUTPUTS)
        if isinstance(spec, str):
            ports[canon] = Port(spec)
        elif isinstance(spec, dict):
            for key in spec:
                if key not in ("name", "factor", "offset"):
                    _unknown(where, f"{fieldname}.{key}", key, ("name", "factor", "offset"))
            if not isinstance(spec.get("name"), str):
                raise UserError(where, f"{fieldname}.name", "missing", "give the FMU variable name")
            ports[canon] = Port(spec["name"],
                                _check_type(spec.get("factor", 1.0), float, where, f"{fieldname}.factor"),
                                _check_type(spec.get("offset", 0.0), float, where, f"{fieldname}.offset"))
        else:
            raise UserError(where, fieldname, f"expected a name or a table, got {spec!r}",
                            '"var" or { name = "var", factor = 1.0, offset = 0.0 }')
    params = v.get("parameters", {})
    if not isinstance(params, dict):
        raise UserError(where, "vehicle.parameters", "must be a table", "write [vehicle.parameters]")
    return Instance("vehicle", (path.parent / v["fmu"]).resolve(), dict(params), ports, where)


def build_system(sc: Scenario, fmu_dir: Path, vehicle: Instance | None = None):
    """(SystemStructure, start values per instance, manipulators) for a scenario."""
    params = {k: dict(v) for k, v in sc.parameters.items()}
    params["driver"].setdefault("road", sc.road)
    if sc.internal_model_copy == "adapted":   # SPEC D8: the driver's copy follows the plant
        for inst in ("vehicle", "steering"):
            for key, value in params[inst].items():
                if key in P.INTERNAL_MODEL_COPY:
                    params["driver"].setdefault(f"im_{key}", value)
    instances = {name: Instance(name, fmu_dir / FMU_OF[name], params[name], {}, str(sc.file))
                 for name in INSTANCES}
    if vehicle is not None:
        if sc.parameters["vehicle"]:
            raise UserError(str(sc.file), "vehicle", f"sets {', '.join(sorted(sc.parameters['vehicle']))} "
                            f"for VehicleBicycle, which --vehicle {vehicle.where} replaces",
                            f"set your FMU's parameters in [vehicle.parameters] of {vehicle.where} "
                            "(and driver.im_* for the driver's belief), or drop [vehicle] / --set vehicle.*")
        instances["vehicle"] = vehicle
        params["vehicle"] = vehicle.parameters
    e = float(params["steering"].get("e", P.STEERING["e"].value))
    manipulators = []
    for spec in sc.inputs:
        signal = make_shape(spec["shape"], spec["fields"])
        if spec["target"] == "front_axle_force":
            if spec["path"] in ("rack", "both"):     # SPEC D4: arrives on the rack as F / e
                manipulators.append(Manipulator("steering", "F_rack_dist", signal, 1.0 / e))
            if spec["path"] in ("body", "both"):
                manipulators.append(Manipulator("vehicle", "F_dist_front", signal))
        else:
            inst, _, port = spec["target"].partition(".")
            manipulators.append(Manipulator(inst, port, signal))
    return SystemStructure(instances), params, manipulators


def list_scenarios():
    out = []
    for path in sorted(SCENARIO_DIR.glob("*.toml")):
        head = tomllib.loads(path.read_text()).get("scenario", {})
        out.append((path.stem, head.get("thesis", ""), head.get("description", "")))
    return out
