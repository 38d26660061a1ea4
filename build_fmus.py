"""Build the DriverNMS, SteeringSystem, VehicleBicycle and SignalSource FMUs with pythonfmu.

    python build_fmus.py [--out DIR]        (also: cosim build [--out DIR])

Each FMU bundles the physics core (nms_models) and fmus_src/fmu_base.py as one package
named after a hash of their sources, and its wrapper under a hashed module name: every
pythonfmu FMU shares the host's one interpreter (interpretation H4), so FMUs from different builds
never import each other's code. The model description is completed with units, each Real
parameter's min / max / nominal (from the parameter table), UnitDefinitions and InitialUnknowns,
which pythonfmu does not write.
"""
from __future__ import annotations

import argparse
import importlib.util
import json
import re
import shutil
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

from cosim import resources   # where the sources are: a clone or an installed wheel
from nms_models.parameters import ENUM_SUFFIX

ROOT = resources.ROOT
CORE = resources.NMS_MODELS
SRC = resources.FMUS_SRC
WRAPPERS = {"DriverNMS": "driver_nms.py", "SteeringSystem": "steering_system.py",
            "VehicleBicycle": "vehicle_bicycle.py",
            "SignalSource": "signal_source.py"}     # a scenario's [[input]] in an SSP (cosim export)
DEFAULT_OUT = resources.default_fmu_dir()   # build/fmus in a clone; see cosim/resources.py


def _load(path: Path, name: str):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _enumerations_of(wrapper_module, model: str) -> dict:
    """<name>_enum -> items, as the FMU's class declares them (fmu_base.ThinSlave.add_choice)."""
    slave = getattr(wrapper_module, model)(instance_name="build")
    return {enum: items for enum, (_, _, items) in slave.enumerations.items()}


def _real_starts_of(wrapper_module, model: str) -> dict:
    """name -> the value a Real variable of the FMU starts with (its attribute on a new instance)."""
    from pythonfmu import Real
    slave = getattr(wrapper_module, model)(instance_name="build")
    return {v.name: float(getattr(slave, v.local_name)) for v in slave.vars.values() if isinstance(v, Real)}


def _bounds_of(wrapper_module, model: str) -> dict:
    """Real parameter -> its FMI min / max / nominal, from the parameter-table entry the FMU
    checks it against (fmu_base.ThinSlave.check_parameters); an unbounded side is left out. FMI's
    min is inclusive: a parameter that must be > min declares min and refuses min itself."""
    slave = getattr(wrapper_module, model)(instance_name="build")
    return {name: {"min": par.min, "max": par.max, "nominal": par.nominal}
            for name, par in slave.parameter_facts.items()}


def _units_of(wrapper_module) -> dict:
    from nms_models import parameters
    tables = (parameters.VEHICLE, parameters.STEERING, parameters.DRIVER, parameters.PREVIEW)
    units = {name: p.unit for table in tables for name, p in table.items()}
    units.update({f"im_{k}": v for k, v in units.items()})
    units.update(wrapper_module.PORT_UNITS)
    return units


def complete_model_description(fmu: Path, units: dict, enumerations: dict, real_starts: dict, bounds: dict):
    """Add unit attributes, the min / max / nominal of each Real parameter (bounds: name ->
    {"min", "max", "nominal"}, None for none), UnitDefinitions, the Enumeration types of the <name>_enum
    parameters (declared Integer by pythonfmu) and InitialUnknowns to modelDescription.xml, and
    write each Real start value exactly: pythonfmu writes 16 significant digits, and a double
    needs 17 to come back the same (Table 2's r_swr came back 1 ulp off, so an importer that sets
    the declared starts ran another car than the FMU's own defaults)."""
    with zipfile.ZipFile(fmu) as z:
        members = {n: z.read(n) for n in z.namelist()}
    root = ET.fromstring(members["modelDescription.xml"])
    used = set()
    variables = root.find("ModelVariables")
    for sv in variables:
        real = sv.find("Real")
        unit = units.get(sv.get("name"))
        if real is not None and unit and unit != "1":
            real.set("unit", unit)
            used.add(unit)
        if real is not None and real.get("start") is not None:
            real.set("start", repr(real_starts[sv.get("name")]))
        if real is not None and sv.get("name") in bounds:
            for attribute, value in bounds[sv.get("name")].items():
                if value is not None:
                    real.set(attribute, repr(float(value)))
        if sv.get("name") in enumerations:
            integer = sv.find("Integer")
            integer.tag = "Enumeration"
            integer.set("declaredType", sv.get("name"))
    position = _after_co_simulation(root)
    if used:
        defs = ET.Element("UnitDefinitions")
        for u in sorted(used):
            ET.SubElement(defs, "Unit", name=u)
        root.insert(position, defs)
        position += 1
    if enumerations:
        types = ET.Element("TypeDefinitions")
        for name, items in enumerations.items():
            enum = ET.SubElement(ET.SubElement(types, "SimpleType", name=name), "Enumeration")
            choice = name.removesuffix(ENUM_SUFFIX)
            ET.SubElement(enum, "Item", name="by_string", value="0", description=f"as the String parameter {choice} says")
            for value, item in enumerate(items, 1):
                ET.SubElement(enum, "Item", name=item, value=str(value))
        root.insert(position, types)
    structure = root.find("ModelStructure")
    outputs = structure.find("Outputs")
    if outputs is not None and structure.find("InitialUnknowns") is None:
        initial = ET.SubElement(structure, "InitialUnknowns")
        for unknown in outputs:
            ET.SubElement(initial, "Unknown", index=unknown.get("index"))
    members["modelDescription.xml"] = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in members.items():
            z.writestr(name, data)


def _after_co_simulation(root) -> int:
    """UnitDefinitions, then TypeDefinitions, come right after CoSimulation (FMI 2.0 schema order)."""
    children = list(root)
    return children.index(root.find("CoSimulation")) + 1


def compile_loader(tmp: Path) -> tuple[Path | None, str]:
    """fmus_src/loader.c compiled for this interpreter: (library, "") or (None, why not).

    The loader is the FMU's binary on Linux: it loads and starts this build's Python when the
    host has none (else one named by NMS_COSIM_PYTHON or on PATH, of this minor version), and
    forwards every call to pythonfmu's binary (docs/importing.md "Which Python an FMU uses")."""
    import sysconfig
    if sys.platform != "linux":
        return None, f"the loader is built on Linux only, not on {sys.platform}"
    gcc = shutil.which("gcc") or shutil.which("cc")
    if gcc is None:
        return None, "no C compiler (gcc or cc) on PATH"
    include = Path(sysconfig.get_config_var("INCLUDEPY") or "")
    if not (include / "Python.h").is_file():
        return None, f"no Python.h in {include} (install the Python development headers)"
    libpython = _libpython()
    if libpython is None:
        return None, "no shared libpython for this interpreter"
    fmi2 = _fmi2_headers()
    search = [p for p in sys.path if p and Path(p).exists() and _inside(p, (sys.prefix, sys.base_prefix, _user_site()))]
    config = tmp / "loader_config.h"
    config.write_text("\n".join([
        "/* written by build_fmus.py: the Python this FMU was built with */",
        f"#define NMS_LIBPYTHON {_c_string(str(libpython))}",
        f"#define NMS_PYTHON_HOME {_c_string(sys.base_prefix)}",
        f"#define NMS_PYTHON_PREFIX {_c_string(sys.prefix)}",
        "static const char *const NMS_PYTHON_PATH[] = {" + ", ".join(map(_c_string, search)) + ", NULL};", ""]))
    library = tmp / "loader.so"
    cmd = [gcc, "-shared", "-fPIC", "-O2", "-Wall", f"-I{include}", f"-I{fmi2}", f"-I{tmp}",
           "-o", str(library), str(SRC / "loader.c"), "-ldl", "-lpthread"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        return None, f"{Path(gcc).name} failed on fmus_src/loader.c: {proc.stderr.strip()}"
    return library, ""


def _libpython() -> Path | None:
    import sysconfig
    libdir = Path(sysconfig.get_config_var("LIBDIR") or "")
    names = [sysconfig.get_config_var(v) for v in ("INSTSONAME", "LDLIBRARY")]
    dirs = [libdir, libdir / (sysconfig.get_config_var("MULTIARCH") or "")]
    for d in dirs:
        for name in filter(None, names):
            if name.endswith((".so", ".so.1.0")) and (d / name).is_file():
                return d / name
    return None


def _fmi2_headers() -> Path:
    import fmpy
    root = Path(fmpy.__file__).resolve().parent
    return next(h.parent for h in sorted(root.rglob("fmi2Functions.h")) if (h.parent / "fmi2FunctionTypes.h").is_file())


def _user_site() -> str:
    import site
    return site.getusersitepackages()


def _inside(path: str, roots) -> bool:
    resolved = Path(path).resolve()
    return any(resolved.is_relative_to(Path(r).resolve()) for r in roots if r)


def _c_string(text: str) -> str:
    return json.dumps(text, ensure_ascii=False)


def install_loader(fmu: Path, loader: Path):
    """binaries/linux64: the loader under the model identifier, pythonfmu's binary beside it."""
    with zipfile.ZipFile(fmu) as z:
        members = {n: z.read(n) for n in z.namelist()}
    native = f"binaries/linux64/{fmu.stem}.so"
    members["binaries/linux64/pythonfmu-export.so"] = members.pop(native)
    members[native] = loader.read_bytes()
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in members.items():
            z.writestr(name, data)


def build(out: Path = DEFAULT_OUT, loader: bool = True) -> list[Path]:
    """Build the FMUs into out. pythonfmu imports the wrappers to write the model description;
    those build-time imports are removed again, so that an FMU later loaded in this process
    runs the code packed in its resources, not the build's."""
    saved_path, saved_modules = list(sys.path), set(sys.modules)
    try:
        return _build(Path(out).resolve(), loader)
    finally:
        sys.path[:] = saved_path
        tag = resources.fmu_source_hash()
        for name in set(sys.modules) - saved_modules:
            if tag in name:
                del sys.modules[name]


def _build(out: Path, loader: bool) -> list[Path]:
    from pythonfmu.builder import FmuBuilder
    out.mkdir(parents=True, exist_ok=True)
    tag, package = resources.fmu_source_hash(), resources.fmu_package()
    built = []
    with tempfile.TemporaryDirectory(prefix="nmsfmu_") as tmp:
        library, why_not = compile_loader(Path(tmp)) if loader else (None, "built with --no-loader")
        sys.path.insert(0, str(ROOT))
        if library is None:
            print(f"build_fmus: plain pythonfmu binaries ({why_not}): C and C++ hosts then need the "
                  f"interpreter preloaded (docs/importing.md)", file=sys.stderr)
        stage = Path(tmp) / package
        stage.mkdir()
        for path in CORE.glob("*.py"):
            shutil.copy2(path, stage / path.name)
        base = re.sub(r"\bnms_models\b", package, (SRC / "fmu_base.py").read_text())
        (stage / "fmu_base.py").write_text(base)
        for model, wrapper in WRAPPERS.items():
            text = (SRC / wrapper).read_text()
            text = text.replace("from fmu_base import", f"from {package}.fmu_base import")
            text = re.sub(r"\bnms_models\b", package, text)
            script = Path(tmp) / f"{Path(wrapper).stem}_{tag}.py"
            script.write_text(text)
            fmu = FmuBuilder.build_FMU(script, dest=out / f"{model}.fmu", project_files=[stage],
                                       needsExecutionTool="false", canHandleVariableCommunicationStepSize="true",
                                       canGetAndSetFMUstate="true", canSerializeFMUstate="true")
            sys.path.insert(0, str(Path(tmp)))
            try:
                wrapper_module = _load(script, f"_units_{model}")
                complete_model_description(Path(fmu), _units_of(wrapper_module),
                                           _enumerations_of(wrapper_module, model),
                                           _real_starts_of(wrapper_module, model),
                                           _bounds_of(wrapper_module, model))
            finally:
                sys.path.remove(str(Path(tmp)))
            if library is not None:
                install_loader(Path(fmu), library)
            built.append(Path(fmu))
    return built


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(DEFAULT_OUT), help="directory for the FMUs")
    parser.add_argument("--no-loader", action="store_true",
                        help="plain pythonfmu binaries, without the loader (docs/importing.md)")
    args = parser.parse_args(argv)
    for fmu in build(Path(args.out), loader=not args.no_loader):
        print(fmu)


if __name__ == "__main__":
    main()
