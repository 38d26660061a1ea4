"""A --vehicle FMU ready to run in a scenario: the mapping checked against the FMU, the
scenario's --set vehicle.* values given to it, the car identified (identify.py, cached) and
what the driver believes of it (interpretations C7)."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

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


def swapped_vehicle(sc: Scenario, vehicle_file: str, identify_cache: Path | None = None) -> SwappedVehicle:
    """Load a --vehicle file; the scenario's --set vehicle.* values go to its FMU (a scenario
    file's [vehicle] table is VehicleBicycle's and refused); check the mapping (units, axes) and
    probe the FMU (identify.py, cached); the driver's beliefs: [driver] of the file, else its
    [identified] values if they are for this FMU, mapping and parameters, else identified now
    (cached in identify_cache, default: identified/ in the default run cache)."""
    from . import identify    # only a swapped vehicle needs these two
    from .units import check_mapping
    swap = load_vehicle_swap(vehicle_file)
    slave = ModelDescription.read(swap.instance.fmu, swap.where, "vehicle.fmu")
    check_mapping(swap, slave)                     # first: is it a vehicle, mapped right
    for key, value in swap.instance.start_values.items():
        slave.check_value(key, value, swap.where, f"vehicle.parameters.{key}")
    for key in sorted(sc.parameters.values["vehicle"]):
        where = sc.parameters.origin[("vehicle", key)]
        if where != "--set":
            raise UserError(where, f"vehicle.{key}", f"sets {key} for VehicleBicycle, which --vehicle {swap.where} "
                            "replaces", f"set your FMU's parameters in [vehicle.parameters] of {swap.where} or with "
                            "--set vehicle.NAME=VALUE (and driver.im_* for the driver's belief), or drop [vehicle]")
        value = sc.parameters.values["vehicle"][key]
        if isinstance(value, float) and value.is_integer() and slave.variables.get(key) is not None \
                and slave.variables[key].type in ("Integer", "Enumeration"):
            value = int(value)
        try:
            slave.check_value(key, value, "--set", f"vehicle.{key}")
        except UserError as err:                   # say which FMU: the one of the --vehicle file
            raise UserError(err.where, err.field, f"{err.problem} (the FMU of --vehicle {swap.where})", err.fix) from None
        swap.instance.start_values[key] = value
    sha = file_digest(swap.instance.fmu)
    key = swap.key(sha)
    identified = swap.identified if swap.identified and swap.identified.get("key") == key else None
    if identified is not None:
        identified = {**identified, "source": f"[identified] of {swap.where}"}
    else:
        identified = identify.equivalent_bicycle(swap, sha, cache=identify_cache)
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
                  "driver_beliefs": source}
    return SwappedVehicle(swap, beliefs, provenance)
