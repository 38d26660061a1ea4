"""Where the files shipped with nms-cosim are, and where its outputs go by default.

The one module that knows the layout; everything else asks it. Two layouts:

    source checkout (pip install -e . of a clone; the tests)
        ROOT = the clone: scenarios/, sweeps/, optimizations/, fmus_src/, nms_models/ at its top
    installed wheel (pip install nms_cosim-*.whl)
        ROOT = site-packages: nms_models/ beside cosim/; the data folders in cosim/_data/
        (pyproject.toml maps them there: [tool.setuptools.package-dir])

Defaults of the outputs that outlive a command (results/ and report/ go to the current folder):

    built FMUs   --fmus / --out, else $NMS_COSIM_FMU_DIR, else build/fmus of the clone,
                 else $XDG_DATA_HOME/nms-cosim/fmus (~/.local/share/nms-cosim/fmus)
    run cache    --cache, else $NMS_COSIM_CACHE_DIR, else .cache/runs of the clone,
                 else $XDG_CACHE_HOME/nms-cosim/runs (~/.cache/nms-cosim/runs)

This module imports nothing of ours: build_fmus.py and every layer may use it.
"""
from __future__ import annotations

import hashlib
import importlib.util
import os
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent        # cosim/
ROOT = PACKAGE.parent                              # the clone, or site-packages
SHIPPED = PACKAGE / "_data"                        # the data folders inside an installed wheel
SOURCE_CHECKOUT = not SHIPPED.is_dir() and (ROOT / "pyproject.toml").is_file()
DATA_FOLDERS = ("scenarios", "sweeps", "optimizations", "fmus_src")
FMU_DIR_ENV, CACHE_DIR_ENV = "NMS_COSIM_FMU_DIR", "NMS_COSIM_CACHE_DIR"
APP = "nms-cosim"


def data_dir(folder: str) -> Path:
    """One of DATA_FOLDERS: scenarios, sweeps, optimizations or fmus_src (every file the FMU
    build bundles besides nms_models)."""
    if folder not in DATA_FOLDERS:
        raise ValueError(f"{folder!r} is not one of {DATA_FOLDERS}")
    return (ROOT if SOURCE_CHECKOUT else SHIPPED) / folder


def _nms_models_dir() -> Path:
    """The nms_models package that `import nms_models` loads, found without importing it."""
    spec = importlib.util.find_spec("nms_models")
    if spec is None or not spec.submodule_search_locations:
        return ROOT / "nms_models"
    return Path(list(spec.submodule_search_locations)[0]).resolve()


SCENARIOS = data_dir("scenarios")
SWEEPS = data_dir("sweeps")
OPTIMIZATIONS = data_dir("optimizations")
FMUS_SRC = data_dir("fmus_src")
NMS_MODELS = _nms_models_dir()
THESIS_DATA = PACKAGE / "studies" / "data"         # transcribed thesis tables (package data)


FMU_PACKAGE_PREFIX = "_nmsfmu_"     # + fmu_source_hash(): the package every FMU bundles its sources as


def fmu_package() -> str:
    """The name of the package the FMUs built from these sources bundle them as (build_fmus.py)."""
    return FMU_PACKAGE_PREFIX + fmu_source_hash()


def fmu_source_hash() -> str:
    """Hash of the sources every FMU bundles (nms_models, fmus_src): the FMUs' package name is
    fmu_package(), so a run can tell FMUs built from other sources."""
    h = hashlib.sha256()
    for path in sorted(NMS_MODELS.glob("*.py")) + sorted(FMUS_SRC.glob("*.py")) + sorted(FMUS_SRC.glob("*.c")):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:10]


def find(name_or_path: str, folder: str, directory: Path | None = None) -> Path:
    """A TOML file named on the command line: an existing path as given; a bare NAME, or
    FOLDER/NAME.toml that does not exist from the current folder, as the shipped one in
    `directory` (default: data_dir(folder)); anything else as given, for the caller's error.
    A folder of the bare name does not hide the shipped file: `cosim run dlc_80 --out dlc_80`
    makes one."""
    p = Path(name_or_path)
    if p.is_absolute() or p.exists() and not (p.is_dir() and len(p.parts) == 1):
        return p
    directory = data_dir(folder) if directory is None else Path(directory)
    if len(p.parts) == 1 and p.suffix != ".toml":
        return directory / f"{p.name}.toml"
    if len(p.parts) == 2 and p.parts[0] == folder and (directory / p.name).is_file():
        return directory / p.name
    return p


def _user_dir(xdg_variable: str, fallback: str, windows_variable: str) -> Path:
    """XDG base directory (an absolute $XDG_..., else ~/fallback); %LOCALAPPDATA% on Windows."""
    base = os.environ.get(xdg_variable, "")
    if not os.path.isabs(base):
        base = os.environ.get(windows_variable, "") if sys.platform == "win32" else ""
    return (Path(base) if base else Path.home() / fallback) / APP


def default_fmu_dir() -> Path:
    """Where `cosim build` writes and `cosim run` / sweep / optimize / report look."""
    if os.environ.get(FMU_DIR_ENV):
        return Path(os.environ[FMU_DIR_ENV]).expanduser()
    if SOURCE_CHECKOUT:
        return ROOT / "build" / "fmus"
    return _user_dir("XDG_DATA_HOME", ".local/share", "LOCALAPPDATA") / "fmus"


def default_cache_dir() -> Path:
    """The run cache of sweep / optimize / report and of the normalised costs of `cosim run`."""
    if os.environ.get(CACHE_DIR_ENV):
        return Path(os.environ[CACHE_DIR_ENV]).expanduser()
    if SOURCE_CHECKOUT:
        return ROOT / ".cache" / "runs"
    return _user_dir("XDG_CACHE_HOME", ".cache", "LOCALAPPDATA") / "runs"


def fmu_dir_rule() -> str:
    """The default FMU folder rule in a few words, for help texts and error messages."""
    last = "build/fmus of the clone" if SOURCE_CHECKOUT else f"$XDG_DATA_HOME/{APP}/fmus (~/.local/share/{APP}/fmus)"
    return f"${FMU_DIR_ENV}, else {last}"


def cache_dir_rule() -> str:
    last = ".cache/runs of the clone" if SOURCE_CHECKOUT else f"$XDG_CACHE_HOME/{APP}/runs (~/.cache/{APP}/runs)"
    return f"${CACHE_DIR_ENV}, else {last}"
