"""--vehicle FILE: your own vehicle FMU in place of VehicleBicycle.

    [vehicle]             fmu = "path/to/vehicle.fmu" (relative to this file)
                          axes = "ISO8855" (default) or "SAE": the FMU's sign convention; with
                          "SAE" every lateral and yaw port is mapped with a negative factor
                          speed_parameter = "name" or { name, factor }: the FMU parameter that
                          sets its forward speed (yours = factor x m/s: 3.6 for km/h); every
                          scenario's speed reaches the car through it (swapped.py), and
                          `cosim identify --speed` sets it
    [vehicle.ports]       canonical port = "fmu variable" or { name, factor, offset }
                          (SSP LinearTransformation: target = factor * source + offset);
                          a port left out is the FMU variable of the canonical name
    [vehicle.parameters]  start values by FMU variable name
    [vehicle.known]       what you know of the car, fixed in the identification (SI): any of
                          m, Iz, a, b, C_f, C_r
    [driver]              what the driver believes about the car: any of im_vx, im_m, im_Iz,
                          im_a, im_b, im_C_f, im_C_r (these win over identified values)
    [identified]          written by `cosim identify`: the equivalent linear bicycle, its fit
                          and the key (FMU, mapping, parameters) it was identified for
"""
from __future__ import annotations

import difflib
import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

from nms_models.parameters import VEHICLE

from ...master import Instance, Port, UserError
from ..scenarios.toml_checks import check_type, read_toml, unknown_key
from ..system.wiring import VEHICLE_INPUTS, VEHICLE_OUTPUTS

AXES = ("ISO8855", "SAE")
BICYCLE = ("vx", "m", "Iz", "a", "b", "C_f", "C_r")      # the equivalent bicycle's parameters
KNOWABLE = BICYCLE[1:]                                    # the speed is measured, never assumed
BELIEFS = tuple(f"im_{k}" for k in BICYCLE)               # the driver's internal-model values
VEHICLE_KEYS = ("fmu", "axes", "speed_parameter", "ports", "parameters", "known")


@dataclass
class VehicleSwap:
    """A --vehicle file: the FMU instance and what is known or believed about the car."""
    path: Path
    instance: Instance
    axes: str = "ISO8855"
    speed_parameter: str | None = None
    speed_factor: float = 1.0                         # the speed parameter = speed_factor x m/s
    known: dict = field(default_factory=dict)         # m, Iz, ... fixed in the identification
    beliefs: dict = field(default_factory=dict)       # [driver] im_* values
    identified: dict | None = None                    # [identified], as cosim identify wrote it

    @property
    def where(self) -> str:
        return str(self.path)

    def key(self, fmu_sha256: str) -> str:
        """What an identification depends on: the FMU's bytes, the mapping, the start values,
        the axes and what is known. A changed one makes identified values stale."""
        blob = json.dumps([fmu_sha256, {c: [p.variable, p.factor, p.offset] for c, p in sorted(self.instance.ports.items())},
                           sorted(self.instance.start_values.items()), self.axes, sorted(self.known.items())],
                          default=str)
        return hashlib.sha256(blob.encode()).hexdigest()[:24]

    def describe(self, fmu_sha256: str, slave) -> dict:
        """The provenance a summary records of the swapped vehicle."""
        return {"file": str(self.path), "fmu": str(self.instance.fmu), "sha256": fmu_sha256,
                "model_name": slave.md.modelName, "fmi_version": slave.md.fmiVersion,
                "generation_tool": slave.md.generationTool, "axes": self.axes,
                "ports": {c: {"name": p.variable, "factor": p.factor, "offset": p.offset}
                          for c, p in sorted(self.instance.ports.items())},
                "parameters": dict(self.instance.start_values), "known": dict(self.known)}


def load_vehicle_swap(path_str: str) -> VehicleSwap:
    path = Path(path_str)
    where = str(path)
    data = read_toml(path, "--vehicle")
    for key in data:
        if key not in ("vehicle", "driver", "identified"):
            unknown_key(where, key, key, ("vehicle", "driver", "identified"))
    v = data.get("vehicle")
    if not isinstance(v, dict) or not isinstance(v.get("fmu"), str):
        raise UserError(where, "vehicle.fmu", "missing", 'add [vehicle] fmu = "path/to/vehicle.fmu"')
    for key in v:
        if key not in VEHICLE_KEYS:
            unknown_key(where, f"vehicle.{key}", key, VEHICLE_KEYS)
    axes = v.get("axes", "ISO8855")
    if axes not in AXES:
        raise UserError(where, "vehicle.axes", f"{axes!r} is not a known axis convention",
                        'give "ISO8855" (x forward, y left, z up) or "SAE" (y right, z down)')
    speed_parameter, speed_factor = _speed_parameter(v.get("speed_parameter"), where)
    ports = _ports(v.get("ports", {}), where)
    params = v.get("parameters", {})
    if not isinstance(params, dict):
        raise UserError(where, "vehicle.parameters", "must be a table", "write [vehicle.parameters]")
    for key, value in params.items():
        if isinstance(value, float) or not isinstance(value, (int, str, bool)):
            check_type(value, (float, int, str, bool), where, f"vehicle.parameters.{key}")
    known = _positive_table(v.get("known", {}), where, "vehicle.known", KNOWABLE, "")
    beliefs = _positive_table(data.get("driver", {}), where, "driver", BELIEFS, "im_")
    identified = data.get("identified")
    if identified is not None and not (isinstance(identified, dict) and isinstance(identified.get("key"), str)
                                       and isinstance(identified.get("driver"), dict)):
        raise UserError(where, "identified", "is not a table written by cosim identify",
                        f"delete [identified] and run 'cosim identify --vehicle {where}'")
    instance = Instance("vehicle", _fmu_file(path, v["fmu"]), dict(params), ports, where)
    return VehicleSwap(path, instance, axes, speed_parameter, speed_factor, known, beliefs, identified)


def _fmu_file(path: Path, name: str) -> Path:
    """[vehicle] fmu, relative to the mapping file; a missing one named with the folder looked
    in and the FMUs there (the user's FMU: `cosim build` builds only ours)."""
    fmu = (path.parent / name).resolve()
    if fmu.exists():
        return fmu                               # a folder or a FIFO: ModelDescription.read names it
    folder = fmu.parent
    present = sorted(p.name for p in folder.glob("*.fmu")) if folder.is_dir() else []
    close = difflib.get_close_matches(fmu.name, present, n=1)
    there = f"did you mean {close[0]!r}? ({len(present)} FMU(s) there)" if close else \
        (f"the FMUs there: {', '.join(present[:5])}" if present else "no .fmu file there")
    looked = f"looked in {folder}" if folder.is_dir() else f"the folder {folder} does not exist"
    raise UserError(str(path), "vehicle.fmu", f"no FMU {fmu.name!r}: {looked}; {there}",
                    f"give the path of your vehicle FMU, relative to {path.name} or absolute")


def _speed_parameter(spec, where: str) -> tuple[str | None, float]:
    """[vehicle] speed_parameter: (FMU parameter, factor) from "name" or { name, factor }."""
    fix = 'give the FMU parameter that sets the forward speed: "speed", or { name = "speed_kmh", factor = 3.6 }'
    if spec is None or isinstance(spec, str):
        return spec, 1.0
    if not isinstance(spec, dict):
        raise UserError(where, "vehicle.speed_parameter", f"{spec!r} is not a name", fix)
    for key in spec:
        if key not in ("name", "factor"):
            unknown_key(where, f"vehicle.speed_parameter.{key}", key, ("name", "factor"))
    if not isinstance(spec.get("name"), str):
        raise UserError(where, "vehicle.speed_parameter.name", "missing", fix)
    factor = check_type(spec.get("factor", 1.0), float, where, "vehicle.speed_parameter.factor")
    if not (math.isfinite(factor) and factor > 0):
        raise UserError(where, "vehicle.speed_parameter.factor", f"must be > 0, got {factor!r}",
                        "give the FMU's speed unit per m/s: 1 for m/s, 3.6 for km/h, 2.23694 for mph")
    return spec["name"], factor


def _ports(table, where: str) -> dict:
    if not isinstance(table, dict):
        raise UserError(where, "vehicle.ports", "must be a table", "write [vehicle.ports] with port = \"fmu variable\"")
    ports = {}
    for canon, spec in table.items():
        fieldname = f"vehicle.ports.{canon}"
        if canon not in VEHICLE_INPUTS + VEHICLE_OUTPUTS:
            unknown_key(where, fieldname, canon, VEHICLE_INPUTS + VEHICLE_OUTPUTS)
        if isinstance(spec, str):
            ports[canon] = Port(spec)
        elif isinstance(spec, dict):
            for key in spec:
                if key not in ("name", "factor", "offset"):
                    unknown_key(where, f"{fieldname}.{key}", key, ("name", "factor", "offset"))
            if not isinstance(spec.get("name"), str):
                raise UserError(where, f"{fieldname}.name", "missing", "give the FMU variable name")
            factor = check_type(spec.get("factor", 1.0), float, where, f"{fieldname}.factor")
            if factor == 0.0:
                raise UserError(where, f"{fieldname}.factor", "must not be 0", "give the unit factor, e.g. 57.2958 for deg")
            ports[canon] = Port(spec["name"], factor,
                                check_type(spec.get("offset", 0.0), float, where, f"{fieldname}.offset"))
        else:
            raise UserError(where, fieldname, f"expected a name or a table, got {spec!r}",
                            '"var" or { name = "var", factor = 1.0, offset = 0.0 }')
    return ports


def _positive_table(table, where: str, name: str, allowed: tuple, prefix: str) -> dict:
    """A table of positive SI values of the bicycle's parameters (prefix im_ for beliefs)."""
    if not isinstance(table, dict):
        raise UserError(where, name, "must be a table", f"write [{name}] with e.g. {allowed[0]} = ...")
    out = {}
    for key, value in table.items():
        if key not in allowed:
            unknown_key(where, f"{name}.{key}", key, allowed)
        value = check_type(value, float, where, f"{name}.{key}")
        if not value > 0:
            unit = VEHICLE[key[len(prefix):]].unit
            raise UserError(where, f"{name}.{key}", f"must be > 0, got {value!r}", f"give it in {unit}")
        out[key] = value
    return out
