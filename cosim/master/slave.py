"""One FMI 2.0 co-simulation FMU instance, loaded with fmpy (FMU2Slave): its lifecycle, fast
Real buffers, and the FMU's own error messages; the extraction of FMU files shared by every
process. What an FMU declares is model_description.py's."""
from __future__ import annotations

import ctypes
import os
import shutil
import tempfile
import time
import zipfile
import zlib
from pathlib import Path

from fmpy import extract
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2Real, fmi2ValueReference
from fmpy.fmi2 import defaultCallbacks

from .errors import UserError
from .model_description import ModelDescription, file_digest

_SLAVES_BY_INSTANCE: dict[str, "Slave"] = {}
_UNZIPPED: dict[tuple, str] = {}


def _unzipped(path: Path) -> str:
    """One extraction per FMU content, shared by every process of this user and kept: the
    shared library of a pythonfmu FMU must never be unloaded (dlclose corrupts the embedded
    interpreter's heap: PythonFMU #213/#228, FMPy #147), so its instances reuse the one loaded
    copy, and a folder per process would be left behind by every killed worker. The folder is
    named by the file's sha256 and appears whole (extracted beside it, then renamed).

    Every rebuild of an FMU is new content: a folder no process has used for UNUSED_DAYS
    (its mtime, renewed at every instantiation) is removed when another one is extracted."""
    st = path.stat()
    key = (str(path.resolve()), st.st_mtime_ns, st.st_size)
    if key not in _UNZIPPED:
        digest = file_digest(path)[:20]            # the summary's sha256: each FMU read once
        root = extraction_root()
        target = root / f"{path.stem}-{digest}"
        if not target.is_dir():
            root.mkdir(parents=True, exist_ok=True)
            _prune(root)
            partial = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=f".{os.getpid()}.partial", dir=root))
            try:
                extract(str(path), unzipdir=str(partial))
                os.rename(partial, target)
            except OSError:
                if not target.is_dir():        # not another process that won the race
                    raise
            finally:
                shutil.rmtree(partial, ignore_errors=True)
        _UNZIPPED[key] = str(target)
    try:
        os.utime(_UNZIPPED[key])               # in use: not pruned
    except OSError:
        pass
    return _UNZIPPED[key]


UNUSED_DAYS = 7


def extraction_root() -> Path:
    uid = os.getuid() if hasattr(os, "getuid") else "user"
    return Path(tempfile.gettempdir()) / f"nms-cosim-{uid}" / "fmus"


def _prune(root: Path):
    """Remove what no process needs: the partial extraction of a process killed while
    extracting, and folders unused for UNUSED_DAYS."""
    for left in root.glob(".*.partial"):
        pid = left.name.rsplit(".", 2)[-2]
        if pid.isdigit() and not _alive(int(pid)):
            shutil.rmtree(left, ignore_errors=True)
    old = time.time() - UNUSED_DAYS * 86400
    for folder in root.iterdir():
        try:
            unused = not folder.name.startswith(".") and folder.is_dir() and folder.stat().st_mtime < old
        except OSError:
            continue
        if unused:
            # renamed away first: a process that takes it up in this moment extracts it anew
            doomed = root / f".{folder.name}.{os.getpid()}.partial"
            try:
                os.rename(folder, doomed)
            except OSError:
                continue
            shutil.rmtree(doomed, ignore_errors=True)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        pass
    return True


def _route_log(env, instance, status, category, message):
    """One logger for all instances (fmpy's formatting proxy keeps a single Python logger):
    messages of warning level and worse go to the slave that sent them (loggingOn lets
    pythonfmu FMUs pass their error messages at all)."""
    slave = _SLAVES_BY_INSTANCE.get(instance.decode("utf-8", "replace") if instance else "")
    if slave is not None and status >= 1:
        text = message.decode("utf-8", "replace") if message else ""
        slave.messages.append((status, " ".join(text.split())))


_LOGGER = fmi2CallbackLoggerTYPE(_route_log)


class Slave:
    """One running instance of an FMU: instantiate, initialize, fast Real buffers, close, and
    the messages it logged. What the FMU declares is its ModelDescription (self.model), read
    once per file and shared with every other reader."""

    def __init__(self, name: str, fmu_path: Path, where: str = "system"):
        self.name = name
        self.model = ModelDescription.read(fmu_path, where, f"{name}.fmu")
        self.path, self.md, self.variables = self.model.path, self.model.md, self.model.variables
        try:                 # extracted now, before any run starts: a damaged archive is bad input
            _unzipped(self.path)
        except (zipfile.BadZipFile, zlib.error, EOFError, NotImplementedError, OSError) as err:
            raise UserError(str(self.path), "fmu", f"cannot extract the FMU ({type(err).__name__}: {err})",
                            "give an intact FMU (for ours: cosim build)") from None
        self.fmu = None
        self.healthy = True          # False once an FMI call of this instance failed
        self.messages: list[tuple[int, str]] = []

    # -- lifecycle ----------------------------------------------------------------------
    def instantiate(self):
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=_unzipped(self.path),
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=self.name)
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = _LOGGER
        self.callbacks.allocateMemory = defaultCallbacks.allocateMemory
        self.callbacks.freeMemory = defaultCallbacks.freeMemory
        if not (self.md.generationTool or "").startswith("PythonFMU"):
            # a C FMU passes printf-style messages: fmpy's native proxy formats them. Not for
            # pythonfmu FMUs: they send finished text, and a '%' in it would be read as a format.
            try:
                from fmpy.logging import addLoggerProxy
                addLoggerProxy(ctypes.byref(self.callbacks))
            except (ImportError, OSError, AttributeError):
                pass
        _SLAVES_BY_INSTANCE[self.name] = self
        self.fmu.instantiate(callbacks=self.callbacks, loggingOn=True)

    def set_start_values(self, values: dict, where: str):
        for name, value in values.items():
            v = self.model.variable(name, ("parameter", "input"), where, f"{self.name}.{name}")
            vr = [v.valueReference]
            try:
                if v.type == "Real":
                    self.fmu.setReal(vr, [float(value)])
                elif v.type in ("Integer", "Enumeration"):
                    self.fmu.setInteger(vr, [int(value)])
                elif v.type == "Boolean":
                    self.fmu.setBoolean(vr, [bool(value)])
                else:
                    self.fmu.setString(vr, [str(value)])
            except (TypeError, ValueError):
                raise UserError(where, f"{self.name}.{name}", f"value {value!r} does not fit type "
                                f"{v.type}", f"give a {v.type} value") from None

    def initialize(self, start_values: dict, where: str, t0: float = 0.0):
        try:
            self.fmu.setupExperiment(startTime=t0)
            self.fmu.enterInitializationMode()
            self.set_start_values(start_values, where)
            self.fmu.exitInitializationMode()
        except UserError:
            raise
        except Exception:
            self.healthy = False
            raise

    def real_io(self, names: list[str]):
        """Preallocated ctypes buffers for fast get/set of a fixed list of Real variables."""
        n = len(names)
        vrs = (fmi2ValueReference * n)(*[self.variables[x].valueReference for x in names])
        return vrs, (fmi2Real * n)(), n

    def first_error(self) -> str:
        """The root cause: the first message of error level (fmi2Error = 3) or worse, else the
        last warning; on one line."""
        errors = [text for status, text in self.messages if status >= 3]
        if errors:
            return errors[0]
        return self.messages[-1][1] if self.messages else "no message from the FMU"

    def close(self):
        """Terminate and free a healthy instance; the library stays loaded (see _unzipped).

        An instance that returned fmi2Error or fmi2Fatal is left alone: freeing a pythonfmu
        instance after its Python code raised corrupts the interpreter's heap (measured: a
        crash in the garbage collector a few runs later)."""
        if self.fmu is not None and self.healthy:
            for call in (self.fmu.terminate, lambda: self.fmu.fmi2FreeInstance(self.fmu.component)):
                try:
                    call()
                except Exception:
                    break
        self.fmu = None
        if _SLAVES_BY_INSTANCE.get(self.name) is self:
            del _SLAVES_BY_INSTANCE[self.name]
