"""Writing a SystemStructure as an SSP 1.0 archive.

    write_ssp("system.ssp", "name", system, stop_time=7.0, step=1e-3)
"""
from __future__ import annotations

import os
import zipfile
from pathlib import Path

from lxml import etree

from ..errors import UserError
from ..model_description import ModelDescription
from ..system import SystemStructure
from .common import ANNOTATION_NS, ANNOTATION_TYPE, FMU_TYPE, NS, SSD_NAME, qualified, validate


def _literal(value, vtype: str) -> tuple[str, str]:
    """(ssv element, value text) of a start value for an FMU variable of vtype."""
    if vtype == "Real":
        return "Real", repr(float(value))
    if vtype in ("Integer", "Enumeration"):       # Enumerations by number: FMPy's runner reads them so
        return "Integer", str(int(value))
    if vtype == "Boolean":
        return "Boolean", "true" if value else "false"
    return "String", str(value)


def write_ssp(path, name: str, system: SystemStructure, stop_time: float, step: float,
              output_interval: float | None = None, description: str = "",
              max_stable_step: float | None = None) -> Path:
    """An SSP 1.0 archive of a system: its FMUs under resources/, one component per instance
    with every output and every connected input as a connector, the connections (port maps as
    ssc:LinearTransformation), the start values as inline parameter bindings and a default
    experiment from 0 to stop_time with the step (and output interval, and the largest macro
    step with which the coupled system is stable, when given) as an annotation."""
    path = Path(path)
    root = etree.Element(qualified("ssd", "SystemStructureDescription"),
                         nsmap={k: NS[k] for k in ("ssc", "ssd", "ssv")},
                         version="1.0", name=name)
    if description:
        root.set("description", description)
    root.set("generationTool", "nms-cosim")
    sys_el = etree.SubElement(root, qualified("ssd", "System"), name=name)
    elements = etree.SubElement(sys_el, qualified("ssd", "Elements"))
    models = {n: ModelDescription.read(inst.fmu, inst.where, f"{n}.fmu") for n, inst in system.instances.items()}
    connected_inputs = {n: set() for n in system.instances}
    for c in system.connections:
        connected_inputs[c.target[0]].add(system.instances[c.target[0]].port(c.target[1]).variable)
    sources = {}
    for n, inst in system.instances.items():
        model = models[n]
        model.check_start_values(inst.start_values, inst.where, n)
        src = f"resources/{Path(inst.fmu).name}"
        if sources.setdefault(src, Path(inst.fmu).resolve()) != Path(inst.fmu).resolve():
            raise UserError(inst.where, f"{n}.fmu", f"two different FMUs are named {Path(inst.fmu).name}",
                            "give the FMU files distinct names")
        comp = etree.SubElement(elements, qualified("ssd", "Component"), name=n, type=FMU_TYPE, source=src,
                                implementation="CoSimulation")
        conns = etree.SubElement(comp, qualified("ssd", "Connectors"))
        for v in model.md.modelVariables:
            if v.causality == "output" or (v.causality == "input" and v.name in connected_inputs[n]):
                c = etree.SubElement(conns, qualified("ssd", "Connector"), name=v.name, kind=v.causality)
                if v.type in ("Real", "Integer", "Boolean", "String"):
                    etree.SubElement(c, qualified("ssc", v.type))
        if not len(conns):
            comp.remove(conns)
        if inst.start_values:
            bindings = etree.SubElement(comp, qualified("ssd", "ParameterBindings"))
            pb = etree.SubElement(bindings, qualified("ssd", "ParameterBinding"))
            values = etree.SubElement(pb, qualified("ssd", "ParameterValues"))
            ps = etree.SubElement(values, qualified("ssv", "ParameterSet"),
                                  version="1.0", name=f"{n}_start_values")
            params = etree.SubElement(ps, qualified("ssv", "Parameters"))
            for var, value in inst.start_values.items():
                kind, text = _literal(value, model.variables[var].type)
                p = etree.SubElement(params, qualified("ssv", "Parameter"), name=var)
                etree.SubElement(p, qualified("ssv", kind), value=text)
    if system.connections:
        cons = etree.SubElement(sys_el, qualified("ssd", "Connections"))
        for c in system.connections:
            sp = system.instances[c.source[0]].port(c.source[1])
            tp = system.instances[c.target[0]].port(c.target[1])
            el = etree.SubElement(cons, qualified("ssd", "Connection"), startElement=c.source[0],
                                  startConnector=sp.variable,
                                  endElement=c.target[0], endConnector=tp.variable)
            factor, offset = tp.factor * sp.factor, tp.factor * sp.offset + tp.offset
            if (factor, offset) != (1.0, 0.0):
                etree.SubElement(el, qualified("ssc", "LinearTransformation"), factor=repr(factor), offset=repr(offset))
    de = etree.SubElement(root, qualified("ssd", "DefaultExperiment"), startTime="0.0", stopTime=repr(float(stop_time)))
    ann = etree.SubElement(etree.SubElement(de, qualified("ssd", "Annotations")), qualified("ssc", "Annotation"),
                           type=ANNOTATION_TYPE)
    exp = etree.SubElement(ann, f"{{{ANNOTATION_NS}}}Experiment", nsmap={"cosim": ANNOTATION_NS},
                           stepSize=repr(float(step)))
    if output_interval is not None:
        exp.set("outputInterval", repr(float(output_interval)))
    if max_stable_step is not None:
        exp.set("maxStableStep", repr(float(max_stable_step)))
    errors = validate(root)
    if errors:                                   # a defect of this writer, not of the user's input
        raise RuntimeError(f"written SSD is not valid SSP 1.0: {errors[0]}")
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
            zf.writestr(SSD_NAME, etree.tostring(root, pretty_print=True, xml_declaration=True, encoding="UTF-8"))
            for src, fmu in sources.items():
                zf.write(fmu, src)
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)
    return path
