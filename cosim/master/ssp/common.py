"""SSP 1.0 names shared by the reader and the writer: namespaces, media types, the experiment
annotation, and schema validation against fmpy's copy of the normative SSP 1.0 schemas."""
from __future__ import annotations

from pathlib import Path

from lxml import etree

NS = {
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "ssm": "http://ssp-standard.org/SSP1/SystemStructureParameterMapping",
}
SSD_NAME = "SystemStructure.ssd"
FMU_TYPE = "application/x-fmu-sharedlibrary"
PARAMETER_SET_TYPE = "application/x-ssp-parameter-set"
# The macro step and the recording interval, which SSP 1.0 has no attribute for, as an
# annotation of ssd:DefaultExperiment:
#   <ssc:Annotation type="org.nms-cosim.experiment"><cosim:Experiment stepSize=".." outputInterval=".."
#                                                    maxStableStep=".."/>
# (maxStableStep: the largest macro step with which the coupled system is stable; cosim simulate
# refuses a longer one)
ANNOTATION_TYPE = "org.nms-cosim.experiment"
ANNOTATION_NS = "urn:nms-cosim:ssp:experiment:1"
SSV_TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration", "Binary")
# which FMU variable types an ssv value type may set
SETS = {"Real": ("Real",), "Integer": ("Integer", "Enumeration"), "Boolean": ("Boolean",),
        "String": ("String",), "Enumeration": ("Enumeration",)}


def schema_of(name: str):
    import fmpy.ssp.ssd
    return etree.XMLSchema(file=str(Path(fmpy.ssp.ssd.__file__).parent / "schema" / name))


def validate(root, schema: str = "SystemStructureDescription.xsd"):
    """The schema errors of an SSD (or, with its schema, an ssv:ParameterSet) element: [] if valid."""
    s = schema_of(schema)
    if s.validate(root):
        return []
    return [f"line {e.line}: {e.message}" for e in s.error_log]


def qualified(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"
