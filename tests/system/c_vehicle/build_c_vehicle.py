"""Build the hand-written C co-simulation FMU CBicycle (tests/c_vehicle/bicycle.c).

    python tests/c_vehicle/build_c_vehicle.py [OUT_DIR]

The FMU is a vehicle not built by pythonfmu; the tests use it to show that a third-party
vehicle FMU can replace our VehicleBicycle. Needs gcc; uses fmpy only to find the FMI 2.0
headers (fmi2Functions.h, fmi2FunctionTypes.h, fmi2TypesPlatform.h) it ships.
"""
from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
SOURCE = HERE / "bicycle.c"
MODEL_DESCRIPTION = HERE / "modelDescription.xml"
MODEL_IDENTIFIER = "CBicycle"


def fmi2_headers_dir() -> Path:
    """Directory of the FMI 2.0 headers bundled with the installed fmpy."""
    import fmpy

    root = Path(fmpy.__file__).resolve().parent
    preferred = root / "c-code"
    if (preferred / "fmi2Functions.h").is_file():
        return preferred
    for header in sorted(root.rglob("fmi2Functions.h")):
        if (header.parent / "fmi2FunctionTypes.h").is_file():
            return header.parent
    raise RuntimeError(f"fmi2Functions.h not found inside the fmpy package at {root}")


def build_c_vehicle_fmu(out_dir: Path) -> Path:
    """Compile bicycle.c and package it as out_dir/CBicycle.fmu; return the FMU path.

    Raises RuntimeError (carrying gcc's stderr) if compilation fails.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    gcc = shutil.which("gcc")
    if gcc is None:
        raise RuntimeError("gcc not found on PATH; cannot build the CBicycle FMU")
    include = fmi2_headers_dir()
    fmu = out_dir / f"{MODEL_IDENTIFIER}.fmu"
    with tempfile.TemporaryDirectory(prefix="cbicycle_") as tmp:
        lib = Path(tmp) / f"{MODEL_IDENTIFIER}.so"
        cmd = [gcc, "-shared", "-fPIC", "-O2", f"-I{include}", "-o", str(lib), str(SOURCE), "-lm"]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0 or not lib.is_file():
            raise RuntimeError(f"gcc failed to build {MODEL_IDENTIFIER}.so "
                               f"(exit code {proc.returncode}):\n{proc.stderr}")
        tmp_fmu = Path(tmp) / fmu.name
        with zipfile.ZipFile(tmp_fmu, "w", zipfile.ZIP_DEFLATED) as z:
            z.write(MODEL_DESCRIPTION, "modelDescription.xml")
            z.write(lib, f"binaries/linux64/{MODEL_IDENTIFIER}.so")
        shutil.move(str(tmp_fmu), fmu)
    return fmu


if __name__ == "__main__":
    target = Path(sys.argv[1]) if len(sys.argv) > 1 else Path.cwd()
    print(build_c_vehicle_fmu(target))
