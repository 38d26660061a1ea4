"""docs/scenarios.md lists every key the code reads, and the parameter rows as the table has them."""
import re
from pathlib import Path

import pytest

from nms_models import parameters
from nms_models.driver import CHOICES, SWITCHES

from cosim.nms.scenarios import SCENARIO_KEYS
from nms_models.signals import SHAPE_FIELDS
from cosim.studies import optimize, sweep

DOC = (Path(__file__).resolve().parents[3] / "docs" / "scenarios.md").read_text()


def _bounds(p):
    if p.min is None and p.max is None:
        return "any"
    if p.max is not None:
        return f"<= {p.max:g}" if p.min is None else f"[{p.min:g}, {p.max:g}]"
    return f"> {p.min:g}" if p.min_exclusive else f">= {p.min:g}"


@pytest.mark.parametrize("name", list(parameters.BY_NAME))
def test_each_parameter_row_matches_the_table(name):
    p = parameters.BY_NAME[name]
    row = re.search(rf"^\| `{re.escape(name)}` \| (.*?) \| (.*?) \| (.*?) \|", DOC, re.M)
    assert row, name
    assert row.groups() == (p.unit, f"{p.value:.6g}", _bounds(p))


def test_every_key_and_shape_is_documented():
    keys = [*SCENARIO_KEYS, *CHOICES, *SWITCHES, "tyre_model", "target", "path", "shape", "target_ay",
            "target_measure", *SHAPE_FIELDS, *(f for fields in SHAPE_FIELDS.values() for f in fields)]
    for fields in (*sweep.FIELDS.values(), *optimize.FIELDS.values(), optimize.FEEL_TARGET):
        keys += list(fields)
    assert [k for k in keys if f"`{k}`" not in DOC and not re.search(rf"\b{k}\b", DOC)] == []
