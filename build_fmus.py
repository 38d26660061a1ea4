"""Build the DriverNMS, SteeringSystem and VehicleBicycle FMUs with pythonfmu.

    python build_fmus.py [--out DIR]        (also: cosim build [--out DIR])

Each FMU bundles the physics core (nms_models) and fmus_src/fmu_base.py as one package
named after a hash of their sources, and its wrapper under a hashed module name: every
pythonfmu FMU shares the host's one interpreter (interpretation H4), so FMUs from different builds
never import each other's code. The model description is completed with units,
UnitDefinitions and InitialUnknowns, which pythonfmu does not write.
"""
from __future__ import annotations

import argparse
import hashlib
import importlib.util
import re
import shutil
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

from cosim import resources   # where the sources are: a clone or an installed wheel

ROOT = resources.ROOT
CORE = resources.NMS_MODELS
SRC = resources.FMUS_SRC
WRAPPERS = {"DriverNMS": "driver_nms.py", "SteeringSystem": "steering_system.py",
            "VehicleBicycle": "vehicle_bicycle.py"}
DEFAULT_OUT = resources.default_fmu_dir()   # build/fmus in a clone; see cosim/resources.py


def source_hash() -> str:
    h = hashlib.sha256()
    for path in sorted(CORE.glob("*.py")) + sorted(SRC.glob("*.py")):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:10]


def _load(path: Path, name: str):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _units_of(wrapper_module) -> dict:
    from nms_models import parameters as P
    units = {name: p.unit for table in (P.VEHICLE, P.STEERING, P.DRIVER, P.PREVIEW) for name, p in table.items()}
    units.update({f"im_{k}": v for k, v in units.items()})
    units.update(wrapper_module.PORT_UNITS)
    return units


def complete_model_description(fmu: Path, units: dict):
    """Add unit attributes, UnitDefinitions and InitialUnknowns to modelDescription.xml."""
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
    if used:
        defs = ET.Element("UnitDefinitions")
        for u in sorted(used):
            ET.SubElement(defs, "Unit", name=u)
        root.insert(_unit_defs_position(root), defs)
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


def _unit_defs_position(root) -> int:
    """UnitDefinitions come right after the CoSimulation element (FMI 2.0 schema order)."""
    children = list(root)
    return children.index(root.find("CoSimulation")) + 1


def build(out: Path = DEFAULT_OUT) -> list[Path]:
    """Build the FMUs into out. pythonfmu imports the wrappers to write the model description;
    those build-time imports are removed again, so that an FMU later loaded in this process
    runs the code packed in its resources, not the build's."""
    saved_path, saved_modules = list(sys.path), set(sys.modules)
    try:
        return _build(Path(out).resolve())
    finally:
        sys.path[:] = saved_path
        tag = source_hash()
        for name in set(sys.modules) - saved_modules:
            if tag in name:
                del sys.modules[name]


def _build(out: Path) -> list[Path]:
    from pythonfmu.builder import FmuBuilder
    sys.path.insert(0, str(ROOT))
    out.mkdir(parents=True, exist_ok=True)
    tag = source_hash()
    package = f"_nmsfmu_{tag}"
    built = []
    with tempfile.TemporaryDirectory(prefix="nmsfmu_") as tmp:
        stage = Path(tmp) / package
        stage.mkdir()
        for path in CORE.glob("*.py"):
            shutil.copy2(path, stage / path.name)
        shutil.copy2(SRC / "fmu_base.py", stage / "fmu_base.py")
        for model, wrapper in WRAPPERS.items():
            text = (SRC / wrapper).read_text()
            text = text.replace("from fmu_base import", f"from {package}.fmu_base import")
            text = re.sub(r"\bnms_models\b", package, text)
            script = Path(tmp) / f"{Path(wrapper).stem}_{tag}.py"
            script.write_text(text)
            fmu = FmuBuilder.build_FMU(script, dest=out / f"{model}.fmu", project_files=[stage],
                                       needsExecutionTool="false", canHandleVariableCommunicationStepSize="false")
            sys.path.insert(0, str(Path(tmp)))
            try:
                complete_model_description(Path(fmu), _units_of(_load(script, f"_units_{model}")))
            finally:
                sys.path.remove(str(Path(tmp)))
            built.append(Path(fmu))
    return built


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(DEFAULT_OUT), help="directory for the FMUs")
    args = parser.parse_args(argv)
    for fmu in build(Path(args.out)):
        print(fmu)


if __name__ == "__main__":
    main()
