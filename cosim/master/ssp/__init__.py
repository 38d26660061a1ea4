"""SSP 1.0 in and out of the generic master: read.py turns an SSP into a SystemStructure,
write.py writes one as an SSP; running an SSP is the tool's (cosim/runner/ssp_run.py)."""
from .read import SspModel, read_ssp
from .write import write_ssp

__all__ = ["SspModel", "read_ssp", "write_ssp"]
