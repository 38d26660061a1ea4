"""Study files (sweeps, optimisations): one head table, arrays of tables, checked fields."""
from __future__ import annotations

import json
from pathlib import Path

from .. import resources
from ..master import UserError
from ..nms.scenarios import resolve
from ..nms.scenarios.toml_checks import read_toml

STUDY_FOLDERS = {"sweep": "sweeps", "optimize": "optimizations"}   # head table -> shipped folder


def read_study(path: str, head: str, fields: dict) -> tuple[dict, dict]:
    """(head table, {array name: [tables]}) with every key known, present and of its type;
    every [[environment]] must name an existing scenario. `path`: a file, or a shipped study by
    name (table6) or as sweeps/table6.toml / optimizations/driver.toml from any folder."""
    path = Path(study_path(path, head))
    where = str(path)
    data = read_toml(Path(path), head)
    other = next((h for h in STUDY_FOLDERS if h != head and h in data and head not in data), None)
    if other:
        raise UserError(where, f"[{other}]", f"this is an {other} file, not a {head} file", f"run it with 'cosim {other}'")
    for table in data:
        if table not in fields:
            raise UserError(where, table, "unknown table", f"use {', '.join(fields)}")
    tables = {}
    for table, spec in fields.items():
        entries = data.get(table)
        entries = [entries] if table == head else entries
        if not isinstance(entries, list) or not entries or not all(isinstance(e, dict) for e in entries):
            raise UserError(where, table, "missing", f"add [{table}]" if table == head else f"add [[{table}]]")
        tables[table] = [_check(e, table if table == head else f"{table}[{i}]", where, spec)
                         for i, e in enumerate(entries)]
    for i, env in enumerate(tables.get("environment", [])):
        if not resolve(env["scenario"]).is_file():
            raise UserError(where, f"environment[{i}].scenario", f"no scenario '{env['scenario']}'",
                            "name one from 'cosim list' or a TOML path")
    return tables.pop(head)[0], tables


def study_path(path, head: str) -> str:
    """The file a study name or path on the command line refers to."""
    return str(resources.find(str(path), STUDY_FOLDERS[head]))


def blame(where: str, field: str, check):
    """Run check(); a UserError it raises is re-raised as the study file's own field (the
    original field and problem kept in the text), so the user knows which line to fix."""
    try:
        check()
    except UserError as err:
        origin = "" if err.where in ("--set", where) else f"{err.where}: "
        raise UserError(where, field, f"{origin}{err.field}: {err.problem}", err.fix) from None


class OptionalKey:
    """A key of a study table that may be left out: its type and the value it then has."""

    def __init__(self, typ: type, default):
        self.typ, self.default = typ, default


def _check(entry: dict, fieldname: str, where: str, fields: dict) -> dict:
    for key in entry:
        if key not in fields:
            raise UserError(where, f"{fieldname}.{key}", "unknown key", f"allowed: {', '.join(fields)}")
    for key, typ in fields.items():
        if isinstance(typ, OptionalKey):
            if key not in entry:
                entry[key] = typ.default
                continue
            typ = typ.typ
        if key not in entry:
            raise UserError(where, f"{fieldname}.{key}", "missing", f"add {key}")
        value = entry[key]
        if typ is float and isinstance(value, int) and not isinstance(value, bool):
            entry[key] = float(value)
        elif not isinstance(value, typ):
            raise UserError(where, f"{fieldname}.{key}", f"expected {typ.__name__}", f"write a {typ.__name__}")
    return entry


def literal(value) -> str:
    """A value as the right-hand side of a --set override."""
    return json.dumps(value) if isinstance(value, str) else repr(value)


def list_studies() -> list[tuple[str, str, str]]:
    """(folder/NAME.toml, thesis, description) of the shipped sweeps, then optimisations (cosim
    list; an unreadable one shows its problem as the description: `cosim list` still lists)."""
    out = []
    for head, folder in STUDY_FOLDERS.items():
        for path in sorted(resources.data_dir(folder).glob("*.toml")):
            try:
                table = read_toml(path, head).get(head)
                table = table if isinstance(table, dict) else {}
                out.append((f"{folder}/{path.name}", str(table.get("thesis", "")),
                            f"cosim {head}: {table.get('description', '')}"))
            except UserError as err:
                out.append((f"{folder}/{path.name}", "", f"cannot read: {err}"))
    return out


def vehicle_file(value: str | None, study: str, flag: str | None = None) -> str | None:
    """The --vehicle mapping of a study: --vehicle on the command line (as given), else the
    file's `vehicle` (relative to the study file); None: our VehicleBicycle."""
    if flag is not None:
        return flag
    if value is None:
        return None
    path = Path(study).parent / value
    if not path.is_file():
        raise UserError(study, "vehicle", f"no mapping file {value!r} (looked for {path.resolve()})",
                        "give the path of your --vehicle TOML, relative to this file, or leave vehicle out")
    return str(path)
