"""The FMU system of a scenario, ready to run: instances and start values from the wiring, a
swapped-in vehicle in place of ours, every value the user set checked against the model
descriptions, the FMUs checked as built from these sources, and the execution with its
controllability watch."""
from __future__ import annotations

import functools
import zipfile
import zlib
from pathlib import Path

from ... import resources
from ...master import AdaptiveStepAlgorithm, FixedStepAlgorithm, Instance, Manipulator, SystemStructure, UserError
from ...master.model_description import ModelDescription
from ...runner.stopping import interruptible
from ..scenarios import Scenario
from ..scenarios.inputs import check_amplitude
from ..vehicles.swapped import SwappedVehicle, swapped_vehicle
from . import wiring
from .watch import ControllabilityWatch

DEFAULT_FMU_DIR = resources.default_fmu_dir()     # where `cosim build` writes (cosim/resources.py)


def build_system(sc: Scenario, fmu_dir: Path, vehicle: SwappedVehicle | None = None):
    """(SystemStructure with start values, manipulators) of a scenario, optionally with a
    swapped-in vehicle: its instance, and the driver's beliefs about it (im_*) where the
    scenario does not set them."""
    plant = dict(sc.parameters.values, vehicle={}) if vehicle else sc.parameters.values
    values = wiring.start_values(plant, sc.parameters.internal_model_copy, sc.experiment.road)
    instances = {name: Instance(name, wiring.fmu_path(fmu_dir, name), values[name], {}, str(sc.file))
                 for name in wiring.INSTANCES}
    if vehicle is not None:
        for key, value in vehicle.beliefs.items():
            instances["driver"].start_values.setdefault(key, value)
        instances["vehicle"] = vehicle.swap.instance
    manipulators = [Manipulator(*route) for route in wiring.route_inputs(sc.experiment.inputs, values["steering"])]
    return SystemStructure(instances, wiring.CONNECTIONS), manipulators


def check_built(fmu_dir: Path, instances=wiring.INSTANCES, models=()):
    """One line naming the folder looked in and the fix when an FMU of ours (the instances',
    and the models named) is not built there, or was built from other sources than these (an
    edited model or an upgraded package: its results would silently be the old model's)."""
    default = Path(fmu_dir).resolve() == DEFAULT_FMU_DIR.resolve()
    fix = ("run 'cosim build', which builds into it" if default
           else f"run 'cosim build --out {fmu_dir}', or give --fmus the folder of the built FMUs")
    paths = [wiring.fmu_path(fmu_dir, i) for i in instances] + [Path(fmu_dir) / f"{m}.fmu" for m in models]
    missing = [path.name for path in paths if not path.is_file()]
    if missing:
        raise UserError(str(fmu_dir), ", ".join(missing),
                        f"FMU not found in {'the default FMU folder (' + resources.fmu_dir_rule() + ')' if default else 'this folder'}",
                        fix)
    current = resources.fmu_package()
    for path in paths:
        try:
            st = path.stat()
            names = _intact_members(str(path.resolve()), st.st_mtime_ns, st.st_size)
        except (zipfile.BadZipFile, OSError, EOFError, zlib.error, NotImplementedError) as err:
            raise UserError(str(path), "fmu", f"is not a readable FMU archive ({err})",      # truncated, overwritten
                            fix.replace("builds into it", "rebuilds it")) from None
        bundles = {n.split("/")[1] for n in names if n.startswith(f"resources/{resources.FMU_PACKAGE_PREFIX}")}
        if bundles != {current}:
            raise UserError(str(path), "build", f"built from other model sources ({', '.join(sorted(bundles)) or 'none'}) "
                            f"than this nms-cosim ({current})", fix.replace("builds into it", "rebuilds it"))


@functools.lru_cache(maxsize=16)
def _intact_members(path: str, mtime_ns: int, size: int) -> tuple:
    """The member names of an FMU archive whose every member reads back with its CRC, once per
    version of the file and process; BadZipFile (or zlib.error, EOFError) when one does not."""
    with zipfile.ZipFile(path) as z:
        bad = z.testzip()
        if bad is not None:
            raise zipfile.BadZipFile(f"bad CRC-32 for {bad}")
        return tuple(z.namelist())


def check_values(sc: Scenario, system: SystemStructure, swapped: bool = False):
    """Every value the user set, against the FMU's model description (name, causality, type),
    refused naming the file or the --set that set it and the field as written there, and every
    input target. A swapped vehicle's values and ports are checked by swapped_vehicle; execution
    checks the rest (the connections, our im_* copies)."""
    slaves = {name: ModelDescription.read(inst.fmu, inst.where, f"{name}.fmu")
              for name, inst in system.instances.items()}
    for (inst, key), where in sc.parameters.origin.items():
        if not (swapped and inst == "vehicle"):
            slaves[inst].check_value(key, sc.parameters.values[inst][key], where, f"{inst}.{key}")
    for i, spec in enumerate(sc.experiment.inputs):
        if spec["target"] != "front_axle_force":
            inst, _, port = spec["target"].partition(".")
            v = slaves[inst].variable(system.instances[inst].port(port).variable, ("input",), str(sc.file),
                                      f"input[{i}].target")
            unit = v.unit or (v.declaredType.unit if getattr(v, "declaredType", None) is not None else None)
            check_amplitude(spec, unit, str(sc.file), f"input[{i}]")


def prepare(sc: Scenario, fmu_dir: Path = DEFAULT_FMU_DIR, vehicle_file=None, observers=(), vehicle=None,
            tolerance: float | None = None):
    """(Execution, road, cones) ready to run, every port and start value checked; vehicle: a
    SwappedVehicle already set up (else one from vehicle_file, if given); tolerance: the
    error-controlled master (AdaptiveStepAlgorithm up to the scenario's max_stable_step) instead
    of the fixed step."""
    if vehicle is None and vehicle_file:
        vehicle = swapped_vehicle(sc, vehicle_file)
    check_built(Path(fmu_dir), [i for i in wiring.INSTANCES if not (vehicle and i == "vehicle")])
    system, manipulators = build_system(sc, Path(fmu_dir), vehicle)
    check_values(sc, system, swapped=vehicle is not None)
    road, cones, follows_road = wiring.road_of(system.instances["driver"].start_values)
    watch = ControllabilityWatch(road if follows_road else None)
    n = sc.numerics
    algorithm = FixedStepAlgorithm(n.step) if tolerance is None else \
        AdaptiveStepAlgorithm(tolerance, n.max_stable_step, n.output_interval)
    execution = interruptible(system, algorithm, sc.numerics.output_interval,
                              manipulators, [*observers, watch])
    return execution, road, cones
