"""What an FMI 2.0 co-simulation FMU declares, read once per file and process and shared by
every reader (FMPy's read_model_description beside its FMU2Slave): variables by name with
their causality and type, the checks of a port or a start value against them, the outputs and
parameter defaults. Nothing here instantiates an FMU."""
from __future__ import annotations

import difflib
import functools
import hashlib
from pathlib import Path

from fmpy import read_model_description

from .errors import UserError

# How a start value of each type is written, in a TOML file and after --set alike (TOML literals)
VALUE_HINT = {"Boolean": "write true or false; 0 and 1 are numbers", "Real": "write a number",
              "Integer": "write a whole number", "Enumeration": "write a whole number",
              "String": 'write a string in quotes, e.g. "text"'}


class ModelDescription:
    """An FMU's declarations; build it with ModelDescription.read (cached per file version)."""

    def __init__(self, path: Path, md):
        self.path, self.md = path, md          # md: fmpy's parsed model description (read-only)
        self.variables = {v.name: v for v in md.modelVariables}

    @classmethod
    def read(cls, fmu_path, where: str = "system", field: str = "fmu") -> "ModelDescription":
        """The model description of an FMI 2.0 co-simulation FMU, or a UserError naming where
        the path came from and the field that named it."""
        fmu_path = Path(fmu_path)
        if not fmu_path.is_file():
            why = "FMU not found" if not fmu_path.exists() else \
                "is a folder, not an FMU file" if fmu_path.is_dir() else "is not a regular file (a FIFO, socket or device)"
            raise UserError(where, field, f"{why}: {fmu_path}", "run 'cosim build' or give the right path")
        try:
            st = fmu_path.stat()
            model = _read(str(fmu_path.resolve()), st.st_mtime_ns, st.st_size)
        except Exception as err:  # fmpy raises several types for broken archives
            raise UserError(where, field, f"cannot read {fmu_path}: {err}",
                            "give an FMI 2.0 co-simulation FMU") from None
        md = model.md
        if md.fmiVersion != "2.0" or md.coSimulation is None:
            raise UserError(where, field, f"{fmu_path.name} is FMI {md.fmiVersion} "
                            f"{'without' if md.coSimulation is None else 'with'} co-simulation",
                            "give an FMI 2.0 co-simulation FMU")
        return model if model.path == fmu_path else cls(fmu_path, md)

    def variable(self, var: str, causality: tuple[str, ...], where: str, field: str):
        v = self.variables.get(var)
        if v is None:
            close = difflib.get_close_matches(var, [n for n, x in self.variables.items() if x.causality in causality], n=3)
            raise UserError(where, field, f"{self.path.name} has no variable '{var}'",
                            f"did you mean {' or '.join(repr(c) for c in close)}?" if close
                            else "check the FMU's variable names")
        if v.causality not in causality:
            raise UserError(where, field, f"'{var}' of {self.path.name} has causality "
                            f"'{v.causality}', expected {' or '.join(causality)}",
                            "map it to a variable of the right causality")
        return v

    def outputs(self) -> list[str]:
        return [v.name for v in self.md.modelVariables if v.causality == "output" and v.type == "Real"]

    def check_start_values(self, values: dict, where: str, instance: str):
        """Every start value names a parameter or input of this FMU and fits its type."""
        for name, value in values.items():
            self.check_value(name, value, where, f"{instance}.{name}")

    def check_value(self, name: str, value, where: str, field: str):
        """One start value: a parameter or input of this FMU, of its type."""
        v = self.variable(name, ("parameter", "input"), where, field)
        number = isinstance(value, (int, float)) and not isinstance(value, bool)
        ok = {"Real": number, "Integer": number and isinstance(value, int),
              "Enumeration": number and isinstance(value, int), "Boolean": isinstance(value, bool),
              "String": isinstance(value, str)}.get(v.type, True)
        if not ok:
            raise UserError(where, field, f"{value!r} is not a {v.type}",
                            f"{VALUE_HINT.get(v.type, f'give a {v.type} value')} ({v.type} variable of {self.path.name})")

    def parameter_values(self, start_values: dict) -> dict:
        """Every parameter of the FMU with the value a run uses: its start value from the model
        description unless start_values sets it."""
        convert = {"Real": float, "Integer": int, "Enumeration": int,
                   "Boolean": lambda s: str(s).lower() in ("true", "1"), "String": str}
        out = {}
        for v in self.md.modelVariables:
            if v.causality != "parameter":
                continue
            if v.name in start_values:
                out[v.name] = start_values[v.name]
            elif v.start is not None:
                out[v.name] = convert.get(v.type, str)(v.start)
        return out


@functools.lru_cache(maxsize=64)
def _read(path: str, mtime_ns: int, size: int) -> ModelDescription:
    """Parsed once per version of an FMU file and process: the checks before a study and every
    run read the same few model descriptions."""
    return ModelDescription(Path(path), read_model_description(path, validate=False))


_DIGESTS: dict[tuple, str] = {}


def file_digest(path: Path) -> str:
    """sha256 of a file (an FMU), computed once per process and version of the file."""
    st = Path(path).stat()
    key = (str(Path(path).resolve()), st.st_mtime_ns, st.st_size)
    if key not in _DIGESTS:
        _DIGESTS[key] = hashlib.sha256(Path(path).read_bytes()).hexdigest()
    return _DIGESTS[key]
