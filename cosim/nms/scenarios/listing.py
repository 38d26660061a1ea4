"""Where scenario files are: a name from scenarios/ or a TOML path (resolve), and the list of
the shipped ones (cosim list)."""
from __future__ import annotations

from pathlib import Path

from ... import resources
from ...master import UserError
from .toml_checks import read_toml

SCENARIO_DIR = resources.SCENARIOS


def resolve(name_or_path: str) -> Path:
    """A scenario name from scenarios/ (or scenarios/NAME.toml from any folder) or a path to a TOML file."""
    return resources.find(name_or_path, "scenarios", SCENARIO_DIR)


def list_scenarios():
    """([(name, thesis, description)], [UserError of an unreadable file]) of scenarios/."""
    if not SCENARIO_DIR.is_dir():
        raise UserError("cosim list", "scenarios", f"no scenario folder at {SCENARIO_DIR}",
                        "reinstall nms-cosim: pip install --force-reinstall a wheel, or pip install -e . in a clone")
    out, problems = [], []
    for path in sorted(SCENARIO_DIR.glob("*.toml")):
        try:
            head = read_toml(path, "scenario").get("scenario")
            if not isinstance(head, dict):
                raise UserError(str(path), "[scenario]", "missing table", "add a [scenario] table")
            out.append((path.stem, str(head.get("thesis", "")), str(head.get("description", ""))))
        except UserError as err:
            problems.append(err)
    return out, problems
