"""--vehicle FILE: your own vehicle FMU in place of VehicleBicycle.

    [vehicle]             fmu = "path/to/vehicle.fmu" (relative to this file)
    [vehicle.ports]       canonical port = "fmu variable" or { name, factor, offset }
                          (SSP LinearTransformation: target = factor * source + offset);
                          a port left out is the FMU variable of the canonical name
    [vehicle.parameters]  start values by FMU variable name
"""
from __future__ import annotations

from pathlib import Path

from ..master import Instance, Port, UserError
from .checks import check_type, read_toml, unknown_key
from .wiring import VEHICLE_INPUTS, VEHICLE_OUTPUTS


def load_vehicle_swap(path_str: str) -> Instance:
    path = Path(path_str)
    where = str(path)
    data = read_toml(path, "--vehicle")
    for key in data:
        if key != "vehicle":
            unknown_key(where, key, key, ("vehicle",))
    v = data.get("vehicle")
    if not isinstance(v, dict) or not isinstance(v.get("fmu"), str):
        raise UserError(where, "vehicle.fmu", "missing", 'add [vehicle] fmu = "path/to/vehicle.fmu"')
    for key in v:
        if key not in ("fmu", "ports", "parameters"):
            unknown_key(where, f"vehicle.{key}", key, ("fmu", "ports", "parameters"))
    ports = {}
    if not isinstance(v.get("ports", {}), dict):
        raise UserError(where, "vehicle.ports", "must be a table", "write [vehicle.ports] with port = \"fmu variable\"")
    for canon, spec in v.get("ports", {}).items():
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
    params = v.get("parameters", {})
    if not isinstance(params, dict):
        raise UserError(where, "vehicle.parameters", "must be a table", "write [vehicle.parameters]")
    for key, value in params.items():
        if isinstance(value, float) or not isinstance(value, (int, str, bool)):
            check_type(value, (float, int, str, bool), where, f"vehicle.parameters.{key}")
    return Instance("vehicle", (path.parent / v["fmu"]).resolve(), dict(params), ports, where)
