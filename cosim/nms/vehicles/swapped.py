"""A --vehicle FMU ready to run in a scenario: the mapping checked against the FMU, the
scenario's --set vehicle.* values given to it, the scenario's speed given to it through the
mapping's speed_parameter, the car identified (identify.py, cached; its probe measures the
speed) and what the driver believes of it (interpretations C7).

The speed of a scenario is its [vehicle] vx, else Table 2's (80 km/h): the one value of
VehicleBicycle a scenario may set with a swapped car, because any car has a forward speed.
`--set vehicle.vx=V` sets it for any car; `--set vehicle.SPEED_PARAMETER=V` sets it in the
FMU's unit. A speed other than the scenario's is named in the summary and warned about."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from nms_models.parameters import VEHICLE

from ...master import UserError
from ...master.model_description import ModelDescription, file_digest
from ..scenarios import Scenario
from .mapping import BELIEFS, VehicleSwap, load_vehicle_swap


@dataclass
class SwappedVehicle:
    """A --vehicle FMU ready to run: checked, identified, and what the driver believes of it."""
    swap: VehicleSwap
    beliefs: dict            # im_* the driver gets (empty: Table 2's, internal_model_copy "nominal")
    provenance: dict         # summary.json's "vehicle"
    warnings: list = field(default_factory=list)     # for summary.json and stderr: e.g. another speed


SPEED_TOLERANCE = 0.01       # relative: the measured speed against the speed the run is for


def swapped_vehicle(sc: Scenario, vehicle_file: str, identify_cache: Path | None = None,
                    progress: bool = False) -> SwappedVehicle:
    """Load a --vehicle file; the scenario's --set vehicle.* values go to its FMU (a scenario
    file's [vehicle] table is VehicleBicycle's and refused, but for its speed vx); check the mapping (units, axes) and
    probe the FMU (identify.py, cached); the driver's beliefs: [driver] of the file, else its
    [identified] values if they are for this FMU, mapping and parameters, else identified now
    (cached in identify_cache, default: identified/ in the default run cache; progress: a
    progress line on a terminal while it identifies). The car must drive at the run's speed
    (the scenario's, or the one --set gave it) within SPEED_TOLERANCE."""
    from . import identify    # only a swapped vehicle needs these two
    from .units import check_mapping
    swap = load_vehicle_swap(vehicle_file)
    slave = ModelDescription.read(swap.instance.fmu, swap.where, "vehicle.fmu")
    check_mapping(swap, slave)                     # first: is it a vehicle, mapped right
    for key, value in swap.instance.start_values.items():
        slave.check_value(key, value, swap.where, f"vehicle.parameters.{key}")
    for key in sorted(sc.parameters.values["vehicle"]):
        where = sc.parameters.origin[("vehicle", key)]
        if key == "vx" and (where != "--set" or "vx" not in slave.variables):
            continue                               # the scenario's speed: _speed gave it to the car
        if where != "--set":
            raise UserError(where, f"vehicle.{key}", f"sets {key} for VehicleBicycle, which --vehicle {swap.where} "
                            "replaces", f"set your FMU's parameters in [vehicle.parameters] of {swap.where} or with "
                            "--set vehicle.NAME=VALUE (and driver.im_* for the driver's belief), or drop [vehicle]; "
                            "only the speed vx reaches a swapped car (through its speed_parameter)")
        value = sc.parameters.values["vehicle"][key]
        if isinstance(value, float) and value.is_integer() and slave.variables.get(key) is not None \
                and slave.variables[key].type in ("Integer", "Enumeration"):
            value = int(value)
        try:
            slave.check_value(key, value, "--set", f"vehicle.{key}")
        except UserError as err:                   # say which FMU: the one of the --vehicle file
            raise UserError(err.where, err.field, f"{err.problem} (the FMU of --vehicle {swap.where})", err.fix) from None
        swap.instance.start_values[key] = value
    speed = _speed(sc, swap, slave)
    sha = file_digest(swap.instance.fmu)
    key = swap.key(sha)
    identified = swap.identified if swap.identified and swap.identified.get("key") == key else None
    if identified is not None:
        identified = {**identified, "source": f"[identified] of {swap.where}"}
    else:
        identified = identify.equivalent_bicycle(swap, sha, cache=identify_cache, progress=progress)
    speed["measured_m_s"] = measured = identified["speed"]     # dX/dt of the probe's straight second
    _check_speed(speed, measured, swap)
    beliefs, source = {}, "Table 2 (internal_model_copy = \"nominal\")"
    if sc.parameters.internal_model_copy == "adapted":
        beliefs = {**identified["driver"], **swap.beliefs}
        source = identified["source"] if not swap.beliefs else f"[driver] of {swap.where}, the rest {identified['source']}"
        poor = {k: v for k, v in identified.get("vaf", {}).items() if v < identify.MIN_VAF}
        if poor and set(swap.beliefs) != set(BELIEFS):
            raise UserError(swap.where, "identified", f"the equivalent bicycle accounts for only "
                            f"{', '.join(f'{v:.1%} of {k}' for k, v in poor.items())} ({identified.get('vaf_band')})",
                            f"give the driver's beliefs in [driver] ({', '.join(BELIEFS)}) of {swap.where}, or use "
                            "internal_model_copy = \"nominal\"")
    provenance = {**swap.describe(sha, slave), "identified": {k: identified.get(k) for k in
                  ("source", "speed", "parameters", "input_hold", "vaf", "vaf_band", "checks")},
                  "driver_beliefs": source, "speed": speed}
    warnings = provenance["warnings"] = []
    if abs(speed["run_m_s"] - speed["scenario_m_s"]) > SPEED_TOLERANCE * speed["scenario_m_s"]:
        warnings.append(f"{speed['set_by']} drives the car at {speed['run_m_s']:.4g} m/s "
                        f"({3.6 * speed['run_m_s']:.4g} km/h), the scenario {sc.name} is for "
                        f"{speed['scenario_m_s']:.4g} m/s ({3.6 * speed['scenario_m_s']:.4g} km/h): this run (and its "
                        "reference run) is at the other speed")
    return SwappedVehicle(swap, beliefs, provenance, warnings)


def _speed(sc: Scenario, swap, slave) -> dict:
    """The speed the run is for (m/s), given to the FMU through speed_parameter; without one,
    a scenario that sets its speed is refused (the car would keep its own)."""
    values, origin = sc.parameters.values["vehicle"], sc.parameters.origin
    flagged = origin.get(("vehicle", "vx")) == "--set"
    own = Scenario.read(str(sc.experiment.file)).parameters.values["vehicle"] if flagged else values  # --set replaced it
    scenario_vx = own.get("vx", VEHICLE["vx"].value)
    run_vx = values["vx"] if flagged else scenario_vx
    speed = {"scenario_m_s": scenario_vx, "run_m_s": run_vx,
             "set_by": "--set vehicle.vx" if flagged else f"the scenario {sc.name}"}
    if swap.speed_parameter is None:
        if "vx" in values and not (flagged and "vx" in slave.variables):    # else the FMU's own vx took it
            raise UserError(swap.where, "vehicle.speed_parameter", f"missing: {speed['set_by']} sets the speed "
                            f"{run_vx:.4g} m/s, and {swap.where} names no FMU parameter for it",
                            'add [vehicle] speed_parameter = "NAME" (the FMU parameter of the forward speed; '
                            '{ name = "NAME", factor = 3.6 } for km/h) to ' + swap.where)
        return speed
    slave.variable(swap.speed_parameter, ("parameter",), swap.where, "vehicle.speed_parameter")
    if origin.get(("vehicle", swap.speed_parameter)) == "--set":      # in the FMU's unit, set already
        return {**speed, "run_m_s": _start(swap, slave) / swap.speed_factor,
                "set_by": f"--set vehicle.{swap.speed_parameter}"}
    value = run_vx * swap.speed_factor
    if not math.isclose(_start(swap, slave), value, rel_tol=1e-6):    # the same: the file's key stays
        swap.instance.start_values[swap.speed_parameter] = value
    return speed


def _start(swap, slave) -> float:
    """The speed parameter's start value: the file's [vehicle.parameters], else the FMU's."""
    name = swap.speed_parameter
    value = swap.instance.start_values.get(name, slave.parameter_values({}).get(name))
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else math.nan


def _check_speed(speed: dict, measured: float, swap):
    """The car drives at the run's speed, within SPEED_TOLERANCE, or the run is refused."""
    target = speed["run_m_s"]
    if abs(measured - target) <= SPEED_TOLERANCE * target:
        return
    via = f"with {swap.speed_parameter} = {target * swap.speed_factor:.6g}" if swap.speed_parameter else \
        "at its own speed (no speed_parameter)"
    raise UserError(swap.where, "vehicle.speed_parameter", f"the car drove at {measured:.4g} m/s (dX/dt driving "
                    f"straight) {via}, but {speed['set_by']} is for {target:.4g} m/s",
                    "name in speed_parameter the FMU parameter of the forward speed, with its factor (yours = "
                    "factor x m/s: 3.6 for km/h)" if swap.speed_parameter else
                    f'add [vehicle] speed_parameter = "NAME" to {swap.where}, or set the speed in [vehicle.parameters]')


def speed_in_run(data: dict, speed: dict) -> str | None:
    """The forward speed the car drove at in the run (the mean of dX/dt along its heading) into
    the provenance's speed; a warning when it is not the run's speed within SPEED_TOLERANCE (a
    car with longitudinal dynamics that slows in the manoeuvre), else None."""
    t, psi = data["time"], data["vehicle.psi"]
    if len(t) < 3:
        return None
    forward = np.gradient(data["vehicle.X"], t) * np.cos(psi) + np.gradient(data["vehicle.Y"], t) * np.sin(psi)
    speed["measured_in_run_m_s"] = measured = float(np.mean(forward))
    if abs(measured - speed["run_m_s"]) <= SPEED_TOLERANCE * speed["run_m_s"]:
        return None
    return (f"the car drove at {measured:.4g} m/s on average in the run (dX/dt along its heading), not at the "
            f"{speed['run_m_s']:.4g} m/s it started at: its speed changed in the manoeuvre")
