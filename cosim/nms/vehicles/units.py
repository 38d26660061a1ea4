"""A swapped vehicle's mapping against the FMU's model description, before anything runs:
every canonical port its own variable of the right causality, and each port's factor against
the unit the FMU declares and the axes the vehicle file declares.

Units: a variable's unit (or its declared type's) is looked up in the FMU's UnitDefinitions;
its BaseUnit gives the SI exponents and the factor (value_SI = factor * value + offset). A unit
without a BaseUnit is looked up by name in KNOWN_UNITS. A unit that neither explains is
undeclared: the plausibility probe (identify.py) catches a wrong scale there.

The expected mapping factor follows from the SSP transformation of the port (system.py):
output  ours = factor * yours + offset  ->  factor = sign * f_unit
input   yours = factor * ours + offset  ->  factor = sign / f_unit
with sign -1 on the lateral and yaw ports of an FMU with SAE axes (wiring.SAE_FLIPPED).
"""
from __future__ import annotations

import math

from nms_models.vehicle import STANDARD_GRAVITY

from ...master import UserError
from ..system import wiring

# SI exponents (kg, m, s, A, K, mol, cd, rad) and factor of the unit names vehicle models use
_M, _S, _RAD, _N = (0, 1, 0, 0, 0, 0, 0, 0), (0, 0, 1, 0, 0, 0, 0, 0), (0, 0, 0, 0, 0, 0, 0, 1), (1, 1, -2, 0, 0, 0, 0, 0)


def _dim(*parts):
    return tuple(sum(p[i] * e for p, e in parts) for i in range(8))


DIMENSIONS = {"m": _dim((_M, 1)), "rad": _dim((_RAD, 1)), "N": _dim((_N, 1)), "m/s": _dim((_M, 1), (_S, -1)),
              "m/s2": _dim((_M, 1), (_S, -2)), "rad/s": _dim((_RAD, 1), (_S, -1))}
DEG = math.pi / 180.0
KNOWN_UNITS = {
    "m": ("m", 1.0), "mm": ("m", 1e-3), "cm": ("m", 1e-2), "km": ("m", 1e3),
    "rad": ("rad", 1.0), "deg": ("rad", DEG), "°": ("rad", DEG), "mrad": ("rad", 1e-3),
    "N": ("N", 1.0), "kN": ("N", 1e3),
    "m/s": ("m/s", 1.0), "km/h": ("m/s", 1 / 3.6), "mm/s": ("m/s", 1e-3),
    "m/s2": ("m/s2", 1.0), "m/s^2": ("m/s2", 1.0), "m/s²": ("m/s2", 1.0), "g": ("m/s2", STANDARD_GRAVITY),
    "g_n": ("m/s2", STANDARD_GRAVITY),
    "rad/s": ("rad/s", 1.0), "deg/s": ("rad/s", DEG),
}
FACTOR_TOLERANCE = 1e-3          # relative: 57.3 for 180/pi passes, 1 for 57.3 does not


def declared_unit(slave, variable: str):
    """(unit name, SI quantity name or None, factor to SI) of an FMU variable, or None when it
    declares no unit. The quantity is None when the unit's dimension is none of ours."""
    v = slave.variables[variable]
    name = v.unit or (v.declaredType.unit if v.declaredType is not None else None)
    if not name:
        return None
    base = next((u.baseUnit for u in slave.md.unitDefinitions if u.name == name), None)
    if base is not None:
        dims = tuple(int(getattr(base, k) or 0) for k in ("kg", "m", "s", "A", "K", "mol", "cd", "rad"))
        quantity = next((q for q, d in DIMENSIONS.items() if d == dims), None)
        return name, quantity, float(base.factor if base.factor is not None else 1.0)
    if name in KNOWN_UNITS:
        return (name, *KNOWN_UNITS[name])
    return None


def expected_sign(port: str, axes: str) -> float:
    return -1.0 if axes == "SAE" and port in wiring.SAE_FLIPPED else 1.0


def check_mapping(swap, slave):
    """Every canonical port of the --vehicle file against the FMU: it exists with the right
    causality, it is its own variable, its factor has the sign of the declared axes and, where
    the FMU declares the unit, the size of that unit."""
    instance, where = swap.instance, swap.where
    used = {}
    for canon in wiring.VEHICLE_INPUTS + wiring.VEHICLE_OUTPUTS:
        causality = "input" if canon in wiring.VEHICLE_INPUTS else "output"
        port = instance.port(canon)
        field = f"vehicle.ports.{canon}"
        slave.variable(port.variable, (causality,), where, field)
        if port.variable in used:
            raise UserError(where, field, f"maps to '{port.variable}', which vehicle.ports.{used[port.variable]} maps to "
                            "as well", "give each port its own FMU variable (a port left out maps to the variable of its name)")
        used[port.variable] = canon
        sign = expected_sign(canon, swap.axes)
        if math.copysign(1.0, port.factor) != sign:
            raise UserError(where, f"{field}.factor", f"{port.factor!r} has the sign of "
                            f"{'ISO 8855' if sign < 0 else 'SAE'} axes, but the file declares {swap.axes} axes",
                            f"use factor {-port.factor!r}, or set [vehicle] axes = "
                            f"\"{'ISO8855' if swap.axes == 'SAE' else 'SAE'}\" if the FMU uses those axes")
        unit = declared_unit(slave, port.variable)
        if unit is None:
            continue
        name, quantity, to_si = unit
        canonical = wiring.VEHICLE_UNITS[canon]
        if quantity != canonical and not (canonical == "rad" and quantity is None and to_si == 1.0):
            raise UserError(where, field, f"'{port.variable}' is in {name}, not a unit of {canonical}",
                            f"map {canon} ({canonical}) to a variable of that quantity")
        expected = sign * (to_si if causality == "output" else 1.0 / to_si)
        if abs(port.factor - expected) > FACTOR_TOLERANCE * abs(expected):
            raise UserError(where, f"{field}.factor", f"{port.factor!r} contradicts the unit of '{port.variable}' ({name}): "
                            f"{'ours = factor x yours' if causality == 'output' else 'yours = factor x ours'} "
                            f"from {canonical} needs {expected!r}", f"set factor = {expected!r}")
