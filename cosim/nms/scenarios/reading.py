"""A scenario TOML file into the parts of a Scenario: its tables ([scenario], [driver] /
[steering] / [vehicle], [[input]]) checked key by key, each problem naming the file."""
from __future__ import annotations

from pathlib import Path

from ...master import UserError
from ..system import wiring
from .inputs import check_input
from .numerics import check_numerics
from .toml_checks import read_toml, unknown_key
from .values import REQUIRED, set_parameter, set_scenario_key


def read_into(sc, path: Path):
    """The file at path into sc (a Scenario with empty parts), then its numerics checked."""
    where = str(path)
    data = read_toml(path, "scenario")
    for key in data:
        if key not in ("scenario", "input", *wiring.INSTANCES):
            unknown_key(where, key, key, ("scenario", "input", *wiring.INSTANCES))
    head = data.get("scenario")
    if not isinstance(head, dict):
        raise UserError(where, "[scenario]", "missing table", "add a [scenario] table with name, "
                        "description, thesis and duration")
    for key in REQUIRED:
        if key not in head:
            raise UserError(where, f"scenario.{key}", "missing", f"add {key} to [scenario]")
    for key, value in head.items():
        set_scenario_key(sc, key, value, where, f"scenario.{key}", base=path.parent)
    for inst in wiring.INSTANCES:
        table = data.get(inst, {})
        if not isinstance(table, dict):
            raise UserError(where, inst, "must be a table of parameter values", f"write [{inst}]")
        for key, value in table.items():
            set_parameter(sc, inst, key, value, where, f"{inst}.{key}")
    inputs = data.get("input", [])
    if not isinstance(inputs, list):
        raise UserError(where, "input", "must be an array of tables", "write [[input]] entries")
    sc.experiment.inputs = [check_input(entry, where, f"input[{i}]") for i, entry in enumerate(inputs)]
    check_numerics(sc)
