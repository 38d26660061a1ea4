"""--set INSTANCE.PARAM=VALUE and --set scenario.KEY=VALUE: the same checks as the file's
values, blamed on "--set"; a road path relative to the current folder."""
from __future__ import annotations

import difflib
import tomllib
from pathlib import Path

from ...master import UserError
from ..system import wiring
from .numerics import check_numerics
from .toml_checks import unknown_key
from .values import SCENARIO_KEYS, set_parameter, set_scenario_key


def apply_overrides(sc, sets: list[str]):
    """--set INSTANCE.PARAM=VALUE or scenario.KEY=VALUE (VALUE as a TOML literal, else a string)."""
    for item in sets:
        if not isinstance(item, str):
            raise UserError("--set", repr(item), "expected INSTANCE.PARAM=VALUE as text", 'e.g. "driver.u_cc=0.5"')
        lhs, eq, rhs = item.partition("=")
        inst, _, key = lhs.strip().partition(".")
        instances = (*wiring.INSTANCES, "scenario")
        if eq and key and inst not in instances:
            close = difflib.get_close_matches(inst, instances, n=1)
            if close:
                raise UserError("--set", item, f"no instance '{inst}'",
                                f"did you mean '{close[0]}.{key}={rhs}'? The instances: {', '.join(instances)}")
        if not eq or inst not in instances or not key:
            raise UserError("--set", item, "expected INSTANCE.PARAM=VALUE",
                            f"e.g. --set driver.u_cc=0.5 (instances: {', '.join(wiring.INSTANCES)}, or scenario)")
        try:
            value = tomllib.loads(f"v = {rhs.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            value = rhs.strip()
        if inst == "scenario":
            if key == "name":
                unknown_key("--set", lhs.strip(), key, set(SCENARIO_KEYS) - {"name"})
            set_scenario_key(sc, key, value, "--set", lhs.strip(), base=Path.cwd())
        else:
            set_parameter(sc, inst, key, value, "--set", lhs.strip(), base=Path.cwd())
        sc.overrides.append(item)
    check_numerics(sc)
