"""A scenario as an SSP 1.0 archive (cosim export SCENARIO --ssp FILE).

The system is the one `cosim run` builds (build.build_system: the FMUs, wiring.CONNECTIONS, the
start values of wiring.start_values with the scenario's parameters and --set), written by the
generic master.ssp.write_ssp. Every String choice the run sets is bound twice: as the String
and as its Enumeration twin <name>_enum (by number), for runners that cannot set Strings
(FMPy's SSP runner). SSP 1.0 has no time functions: each route of an [[input]] becomes a
SignalSource component (its shape, fields and gain as parameter bindings, an amplitude that
the run finds for a target ay found first, as cosim run does) connected to the input the
manipulator of cosim run drives. What an SSP cannot carry is refused: two sources into one
input (a connection's target has one source) and a CSV road (DriverNMS opens the path as given,
relative to the simulating process' working directory; no SSP runner tells it where it
unpacked resources/).
"""
from __future__ import annotations

from pathlib import Path

from nms_models.driver import CHOICES
from nms_models.parameters import ENUM_SUFFIX
from nms_models.road import NAMED_ROADS
from nms_models.vehicle import TYRE_MODELS

from nms_models.signals import TABLE_POINTS, source_parameters

from ...master import Connection, Instance, SystemStructure, UserError
from ...master.model_description import ModelDescription
from ...master.ssp import write_ssp
from ...runner.outputs import usable_folder
from ..scenarios import Scenario
from ..scenarios.numerics import MAX_STABLE_STEP
from . import build, wiring
from .calibrate import calibrate

# The codes of the FMUs' <name>_enum parameters (0 = as the String says), used when the model
# description gives no enumeration items to read them from.
CODES = {**{name: allowed for name, (_, allowed, _) in CHOICES.items() if allowed}, "road": NAMED_ROADS,
         "tyre_model": TYRE_MODELS}


def enum_codes(slave: ModelDescription, name: str) -> dict:
    """value -> code of the <name>_enum twin of a String choice: the FMU's enumeration items,
    else the table above."""
    v = slave.variables.get(name + ENUM_SUFFIX)
    if v is None:
        raise UserError(str(slave.path), f"{slave.name}.{name}{ENUM_SUFFIX}",
                        f"{slave.path.name} has no Enumeration twin of the String {name}, which FMPy's SSP runner "
                        "needs (it cannot set Strings)", "rebuild the FMUs: cosim build")
    items = v.declaredType.items if v.declaredType is not None else []
    if items:
        return {item.name: int(item.value) for item in items}
    return {value: i for i, value in enumerate(CODES.get(name, ()), 1)}


def _boost_curve_for_ssp(steering_values: dict, where: str):
    """The EPS's boost_curve is a file path, not a choice (no Enumeration twin): a CSV cannot
    travel, as a CSV road cannot; the parametric curve's "" is the FMU's default and is left out."""
    curve = steering_values.get("boost_curve")
    if curve:
        raise UserError(where, "steering.boost_curve", f"the boost-curve CSV {curve} cannot travel in an SSP: "
                        "SteeringSystem opens the path as given, and no SSP runner tells it where it unpacked "
                        "the archive's resources/", 'export with steering.boost_curve="" (the parametric curve: '
                        "K_assist, T_boost_knee, K_boost_high), or run the CSV curve with cosim run")
    if curve == "":
        del steering_values["boost_curve"]


def export(sc: Scenario, ssp: Path, fmu_dir: Path = build.DEFAULT_FMU_DIR) -> dict:
    where, fmu_dir = str(sc.file), Path(fmu_dir)
    # built from these sources, and intact: they go into the SSP as they are
    build.check_built(fmu_dir, models=(wiring.SIGNAL_SOURCE,) if sc.experiment.inputs else ())
    system, _ = build.build_system(sc, fmu_dir)
    road = system.instances["driver"].start_values.get("road")
    if road is not None and road not in NAMED_ROADS:
        named = " or ".join(f'"{r}"' for r in NAMED_ROADS)
        raise UserError(where, "scenario.road", f"the CSV road {road} cannot travel in an SSP: DriverNMS opens "
                        "the path as given (relative to the working directory of the process that simulates), "
                        "and no SSP runner tells it where it unpacked the archive's resources/",
                        f"export with road = {named}, or run the CSV road with cosim run")
    _boost_curve_for_ssp(system.instances["steering"].start_values, where)
    usable_folder(Path(ssp).parent, "--ssp", "folder for the SSP", field=str(ssp))
    if Path(ssp).is_dir():
        raise UserError("--ssp", str(ssp), "is a folder", "give the path of the .ssp file to write")
    source = fmu_dir / f"{wiring.SIGNAL_SOURCE}.fmu"
    with_sources(sc, system, source)         # refused before the calibration runs, else with what they find
    calibration = [calibrate(sc, i, fmu_dir) for i, spec in enumerate(sc.experiment.inputs) if "calibrate" in spec]
    system = with_sources(sc, system, source)
    twins = 0
    for name, inst in system.instances.items():
        slave = ModelDescription.read(inst.fmu, inst.where, f"{name}.fmu")
        for var, value in list(inst.start_values.items()):
            v = slave.variables.get(var)
            if v is None or v.type != "String" or var.endswith(ENUM_SUFFIX):
                continue                     # unknown names are reported by write_ssp
            codes = enum_codes(slave, var)
            if value not in codes:
                raise UserError(where, f"{name}.{var}", f"{value!r} has no code in {var}{ENUM_SUFFIX}",
                                f"use one of {', '.join(codes)}")
            inst.start_values[var + ENUM_SUFFIX] = codes[value]
            twins += 1
    h, interval = sc.numerics.step, sc.numerics.output_interval
    # the coupled system's stable limit travels with it: cosim simulate refuses a longer step
    # (each FMU alone takes any step, in internal substeps: docs/numerics.md)
    write_ssp(ssp, sc.name, system, sc.experiment.duration, h, interval,
              description=f"{sc.experiment.description} (thesis {sc.experiment.thesis})",
              max_stable_step=MAX_STABLE_STEP)
    info = {"ssp": str(ssp), "scenario": sc.name, "stop_time": sc.experiment.duration, "step": h,
            "output_interval": interval, "enum_twins": twins,
            "bindings": sum(len(i.start_values) for i in system.instances.values()),
            "signal_sources": [n for n, i in system.instances.items() if n not in wiring.INSTANCES]}
    if calibration:
        info["calibration"] = calibration
    return info


def with_sources(sc: Scenario, system: SystemStructure, source_fmu: Path) -> SystemStructure:
    """The system with one SignalSource instance per route of each [[input]] (input<i>, or
    input<i>_<instance> for a force on both paths), its output y connected to the input the
    manipulator drives in cosim run, with the same gain: y(t_k) is the manipulator's value."""
    routes = wiring.input_routes(sc.experiment.inputs, system.instances["steering"].start_values)
    per_input = [i for i, *_ in routes]
    driven = {c.target for c in system.connections}
    instances, connections = dict(system.instances), list(system.connections)
    for i, inst, port, gain in routes:
        spec, field = sc.experiment.inputs[i], f"input[{i}]"
        if (inst, port) in driven:
            raise UserError(str(sc.file), f"{field}.target", f"{inst}.{port} is driven already (by a connection or "
                            "another [[input]]): cosim run adds them, an SSP connects one source to an input",
                            "give each [[input]] an input of its own, or run this scenario with cosim run")
        driven.add((inst, port))
        try:
            values = source_parameters(spec["shape"], spec["fields"])
        except ValueError as err:
            raise UserError(str(sc.file), f"{field}.time", str(err),
                            f"give the table at most {TABLE_POINTS} points, or run it with cosim run") from None
        name = f"input{i}" if per_input.count(i) == 1 else f"input{i}_{inst}"
        instances[name] = Instance(name, source_fmu, {"shape": spec["shape"], **values, "gain": gain}, {}, str(sc.file))
        connections.append(Connection((name, "y"), (inst, port)))
    return SystemStructure(instances, tuple(connections))
