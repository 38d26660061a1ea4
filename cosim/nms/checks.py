"""Reading user files: TOML with one-line errors naming the file, the field and the fix."""
from __future__ import annotations

import difflib
import math
import tomllib
from pathlib import Path

from ..master import UserError


def read_toml(path: Path, what: str) -> dict:
    if not path.is_file():
        raise UserError(str(path), what, "file not found", "give an existing file or a name from 'cosim list'")
    try:
        return tomllib.loads(path.read_text())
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


def unknown_key(where, field, key, allowed):
    close = difflib.get_close_matches(key, list(allowed), n=1)
    raise UserError(where, field, f"unknown key '{key}'",
                    f"did you mean '{close[0]}'?" if close else f"allowed: {', '.join(sorted(allowed))}")
