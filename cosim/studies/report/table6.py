"""Thesis Table 6 beside ours: the thesis' cells (transcribed in studies/data/thesis_table6.csv)
and the comparison per cell and per trend (direction against the reference row)."""
from __future__ import annotations

import csv

import numpy as np

from ... import resources
from ...runner.summary import Status
from ..sweep import COSTS, Sweep

DATA = resources.THESIS_DATA


def thesis_table6() -> dict:
    """(plant, parameter, value, environment) -> {cost: value or None for 'Uncontr.'}."""
    rows = {}
    with open(DATA / "thesis_table6.csv") as f:
        for r in csv.DictReader(f):
            for env in ("lane_change", "disturbance"):
                rows[(r["scenario"], r["parameter"], float(r["value"]), env)] = \
                    {c: (None if r[f"{env}_{c}"] == "Uncontr." else float(r[f"{env}_{c}"])) for c in COSTS}
    return rows


def compare_table6(sweep: Sweep, rows: list[dict], theirs: dict | None = None) -> tuple[list, dict]:
    """Ours beside the thesis per cell; counts of cells within 10 % and of agreeing trends. A
    trend is the sign of a cell minus its parameter's reference row (the sweep file's
    `reference` value) in the same plant scenario and environment."""
    theirs = thesis_table6() if theirs is None else theirs
    reference = {p["name"]: p["reference"] for p in sweep.parameters}
    ours = {(r["plant"], r["parameter"], r["value"], r["environment"]): r for r in rows}
    cells, within, compared, trends, trend_total = [], 0, 0, 0, 0
    for key, t in theirs.items():
        o = ours.get(key)
        for c in COSTS:
            ov = o.get(c) if o and o["status"] == Status.OK else None
            tv = t[c]
            if ov is not None and tv is not None:
                compared += 1
                within += abs(ov - tv) <= 0.1 * abs(tv)
            cells.append((*key, c, ov, tv))
    for (plant, par, value, env), t in theirs.items():
        if par not in reference or value == reference[par]:
            continue
        ref_key = (plant, par, reference[par], env)
        o, oref, tref = ours.get((plant, par, value, env)), ours.get(ref_key), theirs.get(ref_key)
        if not (o and oref and tref and o["status"] == oref["status"] == Status.OK):
            continue
        for c in COSTS:
            if t[c] is None or tref[c] is None:
                continue
            trend_total += 1
            trends += np.sign(o[c] - oref[c]) == np.sign(t[c] - tref[c])
    return cells, {"cells": len(cells), "compared": compared, "within_10_percent": int(within),
                   "trends_compared": trend_total, "trends_agree": int(trends)}
