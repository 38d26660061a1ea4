"""The [[input]] entries of a scenario: where each goes (target, path), its shape and the
shape's fields (nms_models/signals.py), and an amplitude the run finds for a target ay (calibration)."""
from __future__ import annotations

from ...master import UserError
from ..system import wiring
from nms_models.signals import OPTIONAL, SHAPE_FIELDS
from .toml_checks import check_type, unknown_key

POSITIVE_FIELDS = ("duration", "edge", "frequency", "taper", "f_start", "f_stop")
# The largest |amplitude| (or |value| of a table) an input may have, by the unit of the input it
# drives (interpretation C10): no driver, steering robot or road pushes harder, turns further or
# faster. FRONT_AXLE_FORCE_UNIT: front_axle_force is a force; the FMU's declared unit for the rest.
AMPLITUDE_LIMITS = {"N": 1e6, "N.m": 1e5, "rad": 100.0, "rad/s": 1e4, "m": 1e6, "m/s": 1e3, "m/s2": 1e4}
DEFAULT_AMPLITUDE_LIMIT = 1e6        # an input of another unit, or of none
FRONT_AXLE_FORCE_UNIT = "N"
MEASURES = ("peak", "final")      # of ay: max |ay| over the amplitude window, or its mean over the last second


def check_input(entry, where, fieldname) -> dict:
    """One [[input]] table as {"target", "path", "shape", "fields"[, "calibrate"]}, checked."""
    if not isinstance(entry, dict):
        raise UserError(where, fieldname, "must be a table", "write [[input]] with target and shape")
    entry = dict(entry)
    target = entry.pop("target", None)
    shape = entry.pop("shape", None)
    path = entry.pop("path", None)
    calibrate = check_calibration(entry.pop("target_ay", None), entry.pop("target_measure", None), shape,
                                  where, fieldname)
    if not isinstance(target, str):
        raise UserError(where, f"{fieldname}.target", "missing", 'add target = "INSTANCE.INPUT" or "front_axle_force"')
    if target == "front_axle_force":
        if path not in ("rack", "body", "both"):
            raise UserError(where, f"{fieldname}.path", f"{path!r} is not rack, body or both",
                            'add path = "rack" (interpretation D4), "body" or "both"')
    else:
        inst, _, port = target.partition(".")
        if inst not in wiring.INSTANCES or not port:
            raise UserError(where, f"{fieldname}.target", f"'{target}' is not INSTANCE.INPUT",
                            f"use one of {', '.join(wiring.INSTANCES)} followed by an input name")
        if path is not None:
            raise UserError(where, f"{fieldname}.path", "only front_axle_force takes a path", "remove path")
    if shape not in SHAPE_FIELDS:
        raise UserError(where, f"{fieldname}.shape", f"unknown shape {shape!r}", f"use one of {', '.join(SHAPE_FIELDS)}")
    fields = {}
    for key, value in entry.items():
        if key not in SHAPE_FIELDS[shape]:
            unknown_key(where, f"{fieldname}.{key}", key, SHAPE_FIELDS[shape])
        fields[key] = check_type(value, SHAPE_FIELDS[shape][key], where, f"{fieldname}.{key}")
    optional = OPTIONAL - {"stop"} if shape == "sweep" else OPTIONAL     # a sweep ends: its stop is needed
    for key in SHAPE_FIELDS[shape]:
        if key not in fields and key not in optional:
            raise UserError(where, f"{fieldname}.{key}", "missing", f"add {key} for shape {shape}")
    for key in POSITIVE_FIELDS:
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
    if target == "front_axle_force":
        check_amplitude(spec, FRONT_AXLE_FORCE_UNIT, where, fieldname)
    return spec


def check_amplitude(spec: dict, unit: str | None, where: str, fieldname: str):
    """The input's amplitude (a table's values) within AMPLITUDE_LIMITS of the unit it drives
    (cosim/nms/system/build.py check_values gives the FMU's unit for an INSTANCE.INPUT target)."""
    limit = AMPLITUDE_LIMITS.get(unit or "", DEFAULT_AMPLITUDE_LIMIT)
    fields = spec["fields"]
    values = [("value", v) for v in fields["value"]] if spec["shape"] == "table" else [("amplitude", fields["amplitude"])]
    key, worst = max(values, key=lambda kv: abs(kv[1]))
    if abs(worst) > limit:
        unit_text = f" {unit}" if unit and unit != "1" else ""
        raise UserError(where, f"{fieldname}.{key}", f"|{worst:g}|{unit_text} is more than the {limit:g}{unit_text} "
                        f"an input to {spec['target']} may have", f"give at most {limit:g}{unit_text} (the plausible "
                        "ranges, docs/interpretations.md C10)")


def check_calibration(target_ay, measure, shape, where, fieldname):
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
