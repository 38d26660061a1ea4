"""Reading user files: TOML with one-line errors naming the file, the field and the fix."""
from __future__ import annotations

import difflib
import math
import tomllib
from pathlib import Path

from ... import resources
from ...master import UserError


MAX_TEXT_BYTES = 64 * 2**20      # a scenario, study or mapping file beyond 64 MiB is no such file


def read_text(path: Path, what: str, fix: str = "give an existing file or a name from 'cosim list'") -> str:
    """A user's text file as str: UTF-8 (a BOM is accepted), anything else refused in one line;
    only a regular file is read (a FIFO would block for ever, a device never end)."""
    path = Path(path)
    if path.is_dir():
        raise UserError(str(path), what, "is a folder, not a file", fix)
    if path.exists() and not path.is_file():
        raise UserError(str(path), what, "is not a regular file (a FIFO, socket or device)", "give a text file")
    try:
        if path.stat().st_size > MAX_TEXT_BYTES:
            raise UserError(str(path), what, f"is {path.stat().st_size / 2**20:.0f} MiB, more than the "
                            f"{MAX_TEXT_BYTES // 2**20} MiB a text file of cosim may have", "give the right file")
        raw = path.read_bytes()
    except FileNotFoundError:
        raise UserError(str(path), what, "file not found", did_you_mean_file(path, fix)) from None
    except OSError as err:
        raise UserError(str(path), what, f"cannot read it: {err.strerror}", "check the path and its permissions") from None
    if raw.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise UserError(str(path), what, "is UTF-16 text", "save it as UTF-8")
    if b"\x00" in raw:
        raise UserError(str(path), what, "is a binary file, not text", "give a UTF-8 text file")
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        line = raw[:err.start].count(b"\n") + 1
        raise UserError(str(path), what, f"is not UTF-8 text (line {line}, byte {err.start})",
                        "save it as UTF-8") from None


def read_toml(path: Path, what: str) -> dict:
    text = read_text(path, what)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise UserError(str(path), "TOML", f"malformed: {err}", "fix the TOML syntax") from None


def _type_name(t):
    return " or ".join(x.__name__ for x in t) if isinstance(t, tuple) else t.__name__


def check_type(value, expected, where, field):
    """value as the expected type (an int where a float is expected becomes a float); floats
    must be finite."""
    types = expected if isinstance(expected, tuple) else (expected,)
    if float in types and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if not isinstance(value, types) or isinstance(value, bool) and bool not in types:
        raise UserError(where, field, f"expected {_type_name(expected)}, got {value!r}",
                        f"write a {_type_name(expected)}")
    if isinstance(value, float) and not math.isfinite(value):
        raise UserError(where, field, f"must be finite, got {value!r}", "give a finite number")
    return value


SHIPPED_FOLDERS = ("scenarios", "sweeps", "optimizations")    # typed by name: the suggestion is a name too


def did_you_mean_file(path: Path, fix: str) -> str:
    """The fix of a file that is not there, led by the closest file of its folder (a typo in a
    name): a name for a shipped scenario or study (`cosim run dlc80` -> dlc_80), else a path."""
    try:
        names = [p.stem for p in path.parent.glob(f"*{path.suffix}")] if path.suffix else []
    except OSError:
        names = []
    close = difflib.get_close_matches(path.stem, names, n=1)
    if not close:
        return fix
    shipped = any(path.parent == resources.data_dir(folder) for folder in SHIPPED_FOLDERS)
    return f"did you mean '{close[0] if shipped else path.with_name(close[0] + path.suffix)}'? Otherwise {fix}"


def unknown_key(where, field, key, allowed):
    close = difflib.get_close_matches(key, list(allowed), n=1)
    raise UserError(where, field, f"unknown key '{key}'",
                    f"did you mean '{close[0]}'?" if close else f"allowed: {', '.join(sorted(allowed))}")
