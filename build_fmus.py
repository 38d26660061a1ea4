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


def compile_loader(tmp: Path, standalone: bool = False) -> tuple[Path | None, str]:
    """fmus_src/loader.c compiled for this interpreter: (library, "") or (None, why not).

    The loader is the FMU's binary on Linux: it loads and starts this build's Python when the
    host has none (else one named by NMS_COSIM_PYTHON or on PATH, of this minor version), and
    forwards every call to pythonfmu's binary (docs/importing.md "Which Python an FMU uses").
    standalone: the Python the FMU carries in resources/python instead (python_runtime)."""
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
        "static const char *const NMS_PYTHON_PATH[] = {" + ", ".join(map(_c_string, search)) + ", NULL};",
        *(["#define NMS_STANDALONE 1",
           f"#define NMS_BUNDLED_LIBPYTHON {_c_string(libpython.name)}",
           f"#define NMS_BUNDLED_STDLIB {_c_string(_stdlib_zip_name())}",
           f"#define NMS_BUNDLED_LIBDIR {_c_string(_libdir_name())}"] if standalone else []), ""]))
    library = tmp / ("loader_standalone.so" if standalone else "loader.so")
    cmd = [gcc, "-shared", "-fPIC", "-O2", "-Wall", "-Wno-unused-function", f"-I{include}", f"-I{fmi2}", f"-I{tmp}",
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


def build(out: Path = DEFAULT_OUT, loader: bool = True, standalone: bool = False) -> list[Path]:
    """Build the FMUs into out (standalone: each carrying its own Python, python_runtime).
    pythonfmu imports the wrappers to write the model description; those build-time imports are
    removed again, so that an FMU later loaded in this process runs the code packed in its
    resources, not the build's."""
    saved_path, saved_modules = list(sys.path), set(sys.modules)
    try:
        return _build(Path(out).resolve(), loader, standalone)
    finally:
        sys.path[:] = saved_path
        tag = resources.fmu_source_hash()
        for name in set(sys.modules) - saved_modules:
            if tag in name:
                del sys.modules[name]


def _build(out: Path, loader: bool, standalone: bool) -> list[Path]:
    from pythonfmu.builder import FmuBuilder
    out.mkdir(parents=True, exist_ok=True)
    tag, package = resources.fmu_source_hash(), resources.fmu_package()
    built = []
    with tempfile.TemporaryDirectory(prefix="nmsfmu_") as tmp:
        library, why_not = compile_loader(Path(tmp), standalone) if loader else (None, "built with --no-loader")
        if standalone and library is None:
            from cosim.master.errors import UserError
            raise UserError("--standalone", "loader", f"a standalone FMU needs the loader, which cannot be built: "
                            f"{why_not}", "install gcc and the Python development headers, or build without --standalone")
        runtime = python_runtime(Path(tmp)) if standalone else None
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
            text = text.replace("from fmu_base import", SHARED_PACKAGE.format(package=package)
                                + f"from {package}.fmu_base import", 1)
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
            if runtime is not None:
                add_runtime(Path(fmu), runtime)
            built.append(Path(fmu))
    return built


# Put before a wrapper's first import of the bundled package. Every FMU of a build bundles the
# same package; the first one imported in a process is cached in sys.modules with its __path__ in
# that FMU's unzipped resources. A host that deletes that folder (FMPy's simulate_fmu, after each
# run) would leave the next FMU's imports of modules not loaded yet pointing at nothing: this
# FMU's own copy goes first on the package's path, and folders that are gone are dropped.
SHARED_PACKAGE = """import os as _os
import sys as _sys
_own = _os.path.join(_os.path.dirname(_os.path.abspath(__file__)), "{package}")
if "{package}" in _sys.modules:
    _sys.modules["{package}"].__path__[:] = [_own] + [p for p in _sys.modules["{package}"].__path__
                                                     if p != _own and _os.path.isdir(p)]
"""


# -- standalone FMUs: the Python each carries (build --standalone, docs/importing.md) ------------------
RUNTIME_MEMBER = "resources/python"      # in the FMU; the loader finds it beside binaries/
# Left out of the standard library: what a model that computes never imports (GUI, IDE, package
# installers, test suites, old tools) and the static library; of lib-dynload, the modules of those.
STDLIB_LEFT_OUT = {"site-packages", "lib-dynload", "test", "idlelib", "tkinter", "turtledemo", "turtle.py",
                   "ensurepip", "lib2to3", "distutils", "pydoc_data", "sqlite3", "curses", "dbm", "venv",
                   "__phello__", "__pycache__"}
DYNLOAD_LEFT_OUT = ("_test", "_ctypes_test", "_tkinter", "xx", "_xx", "_curses", "readline", "_sqlite3", "_dbm",
                    "_gdbm", "nis", "ossaudiodev", "spwd", "_crypt", "audioop")
# Anywhere in the bundle: test suites, typing stubs, C headers and static libraries
TREE_LEFT_OUT = {"tests", "test", "idle_test", "__pycache__", "include", "f2py", "distutils", "_pyinstaller", "doc",
                 "conftest.py", "py.typed"}
SUFFIXES_LEFT_OUT = (".pyi", ".pxd", ".h", ".c", ".a", ".pc")
PACKAGES = ("numpy", "numpy.libs", "pythonfmu")
PYTHONFMU_LEFT_OUT = {"resources"}      # pythonfmu's build-time binaries: the FMU has its own


def _stdlib_zip_name() -> str:
    return f"python{sys.version_info.major}{sys.version_info.minor}.zip"


def _libdir_name() -> str:
    return f"python{sys.version_info.major}.{sys.version_info.minor}"


def python_runtime(tmp: Path) -> Path:
    """tmp/python: this interpreter's shared libpython, the standard library compiled into one
    zip, lib-dynload, and numpy and pythonfmu in site-packages, compiled (sourceless .pyc: no
    compilation at the first import, and half the size), each trimmed (STDLIB_LEFT_OUT, ...);
    the interpreter's shared libraries stripped of their debugging symbols when strip is there."""
    import sysconfig
    root = tmp / "python"
    lib = root / "lib" / _libdir_name()
    stdlib = Path(sysconfig.get_paths()["stdlib"])
    site = Path(sysconfig.get_paths()["purelib"])
    (root / "lib").mkdir(parents=True)
    shutil.copy2(_libpython(), root / "lib" / _libpython().name)
    with zipfile.ZipFile(root / "lib" / _stdlib_zip_name(), "w", zipfile.ZIP_DEFLATED) as zf:
        for path in _tree(stdlib, STDLIB_LEFT_OUT):
            if path.suffix == ".py":
                code = _compiled(path, stdlib)
                if code is not None:
                    zf.writestr(str(path.relative_to(stdlib).with_suffix(".pyc")), code)
    dynload = stdlib / "lib-dynload"
    (lib / "lib-dynload").mkdir(parents=True)
    for path in sorted(dynload.glob("*.so")):
        if not path.name.startswith(DYNLOAD_LEFT_OUT):
            shutil.copy2(path, lib / "lib-dynload" / path.name)
    for package in PACKAGES:
        left_out = TREE_LEFT_OUT | (PYTHONFMU_LEFT_OUT if package == "pythonfmu" else set())
        for path in _tree(site / package, left_out):
            target = lib / "site-packages" / path.relative_to(site)
            target.parent.mkdir(parents=True, exist_ok=True)
            if path.suffix == ".py":
                code = _compiled(path, site)
                if code is not None:
                    target.with_suffix(".pyc").write_bytes(code)
            elif not path.name.endswith(SUFFIXES_LEFT_OUT):
                shutil.copy2(path, target)
    strip = shutil.which("strip")
    if strip:      # the interpreter's own libraries; a wheel's (numpy.libs, patched by auditwheel) break
        shared = [root / "lib" / _libpython().name, *(lib / "lib-dynload").glob("*.so")]
        subprocess.run([strip, "--strip-unneeded", *map(str, shared)], capture_output=True)
    return root


def _tree(folder: Path, left_out: set):
    """Every file under folder, without the names in left_out (files or folders, at any depth)."""
    for path in sorted(folder.iterdir()):
        if path.name in left_out or path.is_symlink() and path.is_dir():
            continue
        if path.is_dir():
            yield from _tree(path, left_out)
        elif path.is_file():
            yield path


def _compiled(path: Path, base: Path) -> bytes | None:
    """The .pyc of a source file (unchecked hash: valid without its source); None for a file
    that does not compile (test data in the tree)."""
    from importlib._bootstrap_external import _code_to_hash_pyc
    source = path.read_bytes()
    try:
        code = compile(source, str(path.relative_to(base)), "exec", dont_inherit=True)
    except (SyntaxError, ValueError):
        return None
    return bytes(_code_to_hash_pyc(code, importlib.util.source_hash(source), checked=False))


def add_runtime(fmu: Path, runtime: Path):
    """The runtime into the FMU as resources/python (the loader of a standalone build starts it)."""
    with zipfile.ZipFile(fmu, "a", zipfile.ZIP_DEFLATED) as z:
        for path in sorted(runtime.rglob("*")):
            if path.is_file():
                z.write(path, f"{RUNTIME_MEMBER}/{path.relative_to(runtime)}")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(DEFAULT_OUT), help="directory for the FMUs")
    parser.add_argument("--no-loader", action="store_true",
                        help="plain pythonfmu binaries, without the loader (docs/importing.md)")
    parser.add_argument("--standalone", action="store_true",
                        help="each FMU carries its own Python and numpy: runs on Linux x86-64 without Python")
    args = parser.parse_args(argv)
    if args.standalone and args.no_loader:
        parser.error("--standalone needs the loader: leave out --no-loader")
    for fmu in build(Path(args.out), loader=not args.no_loader, standalone=args.standalone):
        print(fmu)


if __name__ == "__main__":
    main()
