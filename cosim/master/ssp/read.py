"""Reading SSP 1.0 (System Structure and Parameterization) into the generic master's SystemStructure.

    model = read_ssp("system.ssp")          # SystemStructure, bindings, default experiment

read_ssp takes a flat SSP of FMI 2.0 co-simulation FMUs: one top-level system whose elements
are FMU components, Real connections between component connectors (with an optional
ssc:LinearTransformation), ssd:ParameterBindings with inline ssv:ParameterSets or .ssv files in
the archive (prefix honoured; system-level bindings by hierarchical name take precedence), and
ssd:DefaultExperiment with this module's annotation for the step. Every binding becomes a start
value of its instance (Real, Integer, Enumeration, Boolean, String), set in initialisation mode
like every start value of the master; inputs without a connection keep their start values.

It does not use fmpy.ssp.ssd.read_ssd for the structure: that reader drops the
DefaultExperiment and the connector types, looks for LinearTransformation in the wrong
namespace (ssd: instead of ssc:) and ignores a binding's prefix. It uses fmpy's copy of the
normative SSP 1.0 schemas to validate.

Refused, each as one line naming the file, the field and the fix: a missing file, not a zip,
no SystemStructure.ssd, invalid XML, a nested system, a component that is not an FMI 2.0
co-simulation FMU or missing from the archive, a connection to an unknown element, connector
or variable, a non-Real connection, a binding to an unknown variable or with a value of the
wrong type, a parameter mapping, a start time other than 0.
"""
from __future__ import annotations

import atexit
import math
import shutil
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath

from lxml import etree

from ..errors import UserError
from ..model_description import ModelDescription
from ..system import Connection, Instance, Port, SystemStructure
from .common import FMU_TYPE, NS, PARAMETER_SET_TYPE, SETS, SSD_NAME, SSV_TYPES, ANNOTATION_TYPE, validate


@dataclass
class DefaultExperiment:
    """The SSD's DefaultExperiment, with the step, the output interval and the largest stable
    macro step of the coupled system (None: not given, as in a third-party SSP) of our annotation."""
    start_time: float | None = None
    stop_time: float | None = None
    step: float | None = None
    output_interval: float | None = None
    max_stable_step: float | None = None


@dataclass
class SspModel:
    file: Path
    name: str
    system: SystemStructure
    experiment: DefaultExperiment
    ignored_connections: list = field(default_factory=list)   # to or from the system's own connectors


# -- reading --------------------------------------------------------------------------------
_EXTRACTED: dict[tuple, Path] = {}


def _extract(path: Path) -> Path:
    """One extraction per SSP file (and version of it) and process, removed at exit: the FMUs'
    libraries stay loaded until then (slave.py)."""
    st = path.stat()
    key = (str(path.resolve()), st.st_mtime_ns, st.st_size)
    if key not in _EXTRACTED:
        if not _EXTRACTED:
            atexit.register(lambda: [shutil.rmtree(d, ignore_errors=True) for d in _EXTRACTED.values()])
        target = Path(tempfile.mkdtemp(prefix="cosim_ssp_"))
        with zipfile.ZipFile(path) as zf:
            for member in zf.namelist():
                p = PurePosixPath(member)
                if p.is_absolute() or ".." in p.parts:
                    raise UserError(str(path), member, "archive member points outside the archive",
                                    "give an SSP whose members are relative paths")
            try:
                zf.extractall(target)
            except Exception as err:           # a damaged member (bad CRC, truncated data) or a full disk
                shutil.rmtree(target, ignore_errors=True)
                raise UserError(str(path), "file", f"cannot extract the archive ({type(err).__name__}: {err})",
                                "give an intact .ssp archive (cosim export writes one)") from None
        _EXTRACTED[key] = target
    return _EXTRACTED[key]








def _float(text, where, fieldname):
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise UserError(where, fieldname, f"{text!r} is not a number", "give a number in s") from None
    return value


def read_ssp(path) -> SspModel:
    path = Path(path)
    where = str(path)
    if not path.is_file():
        raise UserError(where, "file", "SSP file not found", "give the path of an .ssp archive (cosim export writes one)")
    if not zipfile.is_zipfile(path):
        raise UserError(where, "file", "not a zip archive, so not an SSP",
                        "give an .ssp archive (a zip with SystemStructure.ssd and the FMUs under resources/)")
    with zipfile.ZipFile(path) as zf:
        if SSD_NAME not in zf.namelist():
            raise UserError(where, SSD_NAME, "missing from the archive",
                            "an SSP holds its system as SystemStructure.ssd at the top of the zip")
    root_dir = _extract(path)
    ssd_where = f"{where}: {SSD_NAME}"
    try:
        root = etree.parse(str(root_dir / SSD_NAME)).getroot()
    except etree.XMLSyntaxError as err:
        raise UserError(ssd_where, "XML", str(err), "write well-formed XML") from None
    errors = validate(root)
    if errors:
        raise UserError(ssd_where, "schema", f"not valid SSP 1.0: {errors[0]}",
                        "make it valid against the SSP 1.0 SystemStructureDescription schema")
    system_el = root.find("ssd:System", NS)
    system_name = system_el.get("name")
    components, models = {}, {}
    for el in system_el.findall("ssd:Elements/*", NS):
        name = el.get("name")
        kind = etree.QName(el).localname
        if kind != "Component":
            raise UserError(ssd_where, f"{system_name}.{name}", f"a {kind} element: only FMU components are supported",
                            "flatten the SSP to one system of FMU components")
        components[name] = el
        models[name] = _component_model(el, name, root_dir, ssd_where)
    instances = {name: Instance(name, models[name].path, {}, {}, where) for name in components}
    for name, el in components.items():
        _check_connectors(el, name, models[name], ssd_where)
    connections, ignored = _connections(system_el, components, models, instances, ssd_where)
    _apply_bindings(system_el, components, models, instances, root_dir, ssd_where)
    return SspModel(path, root.get("name") or system_name, SystemStructure(instances, tuple(connections)),
                    _experiment(root, ssd_where), ignored)


def _component_model(el, name, root_dir, where) -> ModelDescription:
    ctype = el.get("type", FMU_TYPE)
    if ctype != FMU_TYPE:
        raise UserError(where, f"{name}.type", f"component type {ctype!r} is not an FMU",
                        f"reference FMUs only (type {FMU_TYPE})")
    if el.get("implementation", "any") == "ModelExchange":
        raise UserError(where, f"{name}.implementation", "ModelExchange requested",
                        "use implementation=\"CoSimulation\" or \"any\" with a co-simulation FMU")
    source = el.get("source")
    p = PurePosixPath(source)
    if ":" in source or p.is_absolute() or ".." in p.parts:
        raise UserError(where, f"{name}.source", f"{source!r} is not a path inside the archive",
                        "put the FMU into the SSP, e.g. source=\"resources/Model.fmu\"")
    fmu = root_dir / p
    if not fmu.is_file():
        raise UserError(where, f"{name}.source", f"{source} is not in the archive",
                        f"add {source} to the SSP or correct the source")
    return ModelDescription.read(fmu, where, f"{name}.fmu")


def _check_connectors(el, name, model, where):
    """Each declared connector is a variable of the FMU with the right causality and type."""
    for c in el.findall("ssd:Connectors/ssd:Connector", NS):
        cname, kind = c.get("name"), c.get("kind")
        fieldname = f"{name}.Connectors.{cname}"
        causality = {"input": ("input",), "output": ("output",), "parameter": ("parameter",),
                     "calculatedParameter": ("calculatedParameter",)}.get(kind)
        if causality is None:
            raise UserError(where, fieldname, f"kind {kind!r} on an FMU component",
                            "use input, output, parameter or calculatedParameter")
        v = model.variable(cname, causality, where, fieldname)
        for t in c:
            if etree.QName(t).namespace == NS["ssc"] and etree.QName(t).localname in SSV_TYPES:
                declared = etree.QName(t).localname
                if declared != v.type:
                    raise UserError(where, fieldname, f"declared {declared}, but {model.path.name} has a {v.type}",
                                    f"declare <ssc:{v.type}/> or leave the type out")


def _connections(system_el, components, models, instances, where):
    """(master Connections, ignored system-level connections). A LinearTransformation goes into
    the target instance's port map: fmu input = factor * source + offset."""
    out, ignored, connected = [], [], {}
    declared = {name: {c.get("name"): c.get("kind") for c in el.findall("ssd:Connectors/ssd:Connector", NS)}
                for name, el in components.items()}
    for i, c in enumerate(system_el.findall("ssd:Connections/ssd:Connection", NS)):
        ends = [(c.get("startElement"), c.get("startConnector")), (c.get("endElement"), c.get("endConnector"))]
        label = " -> ".join(f"{e}.{k}" if e else k for e, k in ends)
        fieldname = f"Connections[{i}] {label}"
        if any(e is None for e, _ in ends):
            ignored.append(label)
            continue
        for element, connector in ends:
            if element not in components:
                raise UserError(where, fieldname, f"no element named {element!r}",
                                f"use one of {', '.join(components)}")
            if connector not in declared[element]:
                models[element].variable(connector, ("input", "output"), where, fieldname)
                raise UserError(where, fieldname, f"{element} declares no connector {connector!r}",
                                f"add <ssd:Connector name=\"{connector}\" .../> to {element}'s Connectors")
        kinds = [declared[e][k] for e, k in ends]
        if sorted(kinds) != ["input", "output"]:
            raise UserError(where, fieldname, f"connects a {kinds[0]} to a {kinds[1]}",
                            "connect an output to an input (parameter connections are not supported)")
        source, target = ends if kinds[0] == "output" else ends[::-1]
        vs = models[source[0]].variable(source[1], ("output",), where, fieldname)
        vt = models[target[0]].variable(target[1], ("input",), where, fieldname)
        if vs.type != "Real" or vt.type != "Real":
            raise UserError(where, fieldname, f"a {vs.type} -> {vt.type} connection: the master exchanges Reals only",
                            "connect Real variables")
        if target in connected:
            raise UserError(where, fieldname, f"{target[0]}.{target[1]} is already connected to {connected[target]}",
                            "connect each input once")
        connected[target] = f"{source[0]}.{source[1]}"
        factor, offset = 1.0, 0.0
        t = c.find("ssc:LinearTransformation", NS)
        for other in ("BooleanMappingTransformation", "IntegerMappingTransformation",
                      "EnumerationMappingTransformation"):
            if c.find(f"ssc:{other}", NS) is not None:
                raise UserError(where, fieldname, f"{other} on a Real connection", "use ssc:LinearTransformation")
        if t is not None:
            factor, offset = float(t.get("factor", 1.0)), float(t.get("offset", 0.0))
        units = [_unit(v) for v in (vs, vt)]
        if None not in units and units[0] != units[1] and c.get("suppressUnitConversion", "false") not in ("true", "1"):
            raise UserError(where, fieldname, f"units differ ({units[0]} -> {units[1]}) and the master converts none",
                            "set suppressUnitConversion=\"true\" and give the conversion as ssc:LinearTransformation")
        if (factor, offset) != (1.0, 0.0):
            instances[target[0]].ports[target[1]] = Port(target[1], factor, offset)
        out.append(Connection(source, target))
    return out, ignored


def _unit(v):
    return v.unit or (v.declaredType.unit if v.declaredType is not None else None)


def _parameter_sets(binding, root_dir, where, fieldname):
    """The ssv:ParameterSet elements of one ssd:ParameterBinding (inline or a file in the archive)."""
    btype = binding.get("type", PARAMETER_SET_TYPE)
    if btype != PARAMETER_SET_TYPE:
        raise UserError(where, fieldname, f"parameter source type {btype!r}", f"use {PARAMETER_SET_TYPE} (.ssv)")
    if binding.find("ssd:ParameterMapping", NS) is not None:
        raise UserError(where, f"{fieldname}.ParameterMapping", "parameter mappings are not supported",
                        "name the FMU variables in the parameter set itself")
    source = binding.get("source")
    if source is None:
        return binding.findall("ssd:ParameterValues/ssv:ParameterSet", NS)
    p = PurePosixPath(source)
    if binding.get("sourceBase", "SSD") != "SSD" or ":" in source or p.is_absolute() or ".." in p.parts:
        raise UserError(where, f"{fieldname}.source", f"{source!r} is not a file of the archive",
                        "put the .ssv into the SSP and give its path relative to the SSD")
    file = root_dir / p
    if not file.is_file():
        raise UserError(where, f"{fieldname}.source", f"{source} is not in the archive", f"add {source} to the SSP")
    try:
        ssv = etree.parse(str(file)).getroot()
    except etree.XMLSyntaxError as err:
        raise UserError(f"{where}: {source}", "XML", str(err), "write well-formed XML") from None
    errors = validate(ssv, "SystemStructureParameterValues.xsd")
    if errors:
        raise UserError(f"{where}: {source}", "schema", f"not a valid SSP 1.0 parameter set: {errors[0]}",
                        "make it valid against SystemStructureParameterValues.xsd")
    return [ssv]


def _value(p, v, model, where, fieldname):
    """The Python value of an ssv:Parameter for FMU variable v, checked against its type."""
    typed = [t for t in p if etree.QName(t).namespace == NS["ssv"] and etree.QName(t).localname in SSV_TYPES]
    if not typed:
        raise UserError(where, fieldname, "parameter without a value", "add <ssv:Real value=.../> or another type")
    kind, text = etree.QName(typed[0]).localname, typed[0].get("value")
    if kind == "Binary" or v.type not in SETS.get(kind, ()):
        raise UserError(where, fieldname, f"ssv:{kind} value for {v.type} variable '{v.name}' of {model.path.name}",
                        f"give it as ssv:{'Integer' if v.type == 'Enumeration' else v.type}")
    if kind == "Real":
        value = float(text)
        if not math.isfinite(value):
            raise UserError(where, fieldname, f"{text} is not finite", "give a finite value")
        return value
    if kind == "Integer":
        return int(text)
    if kind == "Boolean":
        return text.strip() in ("true", "1")
    if kind == "String":
        return text
    items = {item.name: int(item.value) for item in (v.declaredType.items if v.declaredType is not None else [])}
    if text not in items:
        raise UserError(where, fieldname, f"{text!r} is not an item of {v.name}'s enumeration",
                        f"use one of {', '.join(items)}" if items else "give the value as ssv:Integer")
    return items[text]


def _apply_bindings(system_el, components, models, instances, root_dir, where):
    """Component bindings in document order, then the system's (which take precedence)."""
    def bind(instance, var, p, fieldname):
        model = models[instance]
        v = model.variable(var, ("parameter", "input"), where, fieldname)
        instances[instance].start_values[var] = _value(p, v, model, where, fieldname)

    for name, el in components.items():
        for j, b in enumerate(el.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS)):
            for ps in _parameter_sets(b, root_dir, where, f"{name}.ParameterBindings[{j}]"):
                for p in ps.findall("ssv:Parameters/ssv:Parameter", NS):
                    var = b.get("prefix", "") + p.get("name")
                    bind(name, var, p, f"{name}.ParameterBindings[{j}].{var}")
    for j, b in enumerate(system_el.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS)):
        for ps in _parameter_sets(b, root_dir, where, f"{system_el.get('name')}.ParameterBindings[{j}]"):
            for p in ps.findall("ssv:Parameters/ssv:Parameter", NS):
                full = b.get("prefix", "") + p.get("name")
                fieldname = f"{system_el.get('name')}.ParameterBindings[{j}].{full}"
                owner = max((c for c in components if full.startswith(c + ".")), key=len, default=None)
                if owner is None:
                    raise UserError(where, fieldname, "names no component's variable",
                                    f"write ELEMENT.VARIABLE with ELEMENT one of {', '.join(components)}")
                bind(owner, full[len(owner) + 1:], p, fieldname)


def _experiment(root, where) -> DefaultExperiment:
    ex = DefaultExperiment()
    de = root.find("ssd:DefaultExperiment", NS)
    if de is None:
        return ex
    for attr, key in (("startTime", "start_time"), ("stopTime", "stop_time")):
        if de.get(attr) is not None:
            setattr(ex, key, float(de.get(attr)))
    for a in de.findall("ssd:Annotations/ssc:Annotation", NS):
        if a.get("type") != ANNOTATION_TYPE:
            continue
        for child in a:
            for attr, key in (("stepSize", "step"), ("outputInterval", "output_interval"),
                              ("maxStableStep", "max_stable_step")):
                if child.get(attr) is not None:
                    setattr(ex, key, _float(child.get(attr), where, f"DefaultExperiment annotation {attr}"))
    return ex
