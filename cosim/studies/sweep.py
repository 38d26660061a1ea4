"""`cosim sweep SWEEPFILE --out DIR`: the sensitivity table of thesis 6.5 (Table 6) and its kin.

A sweep file names environments (base scenarios), plant scenarios (--set overrides on
them) and parameters with values; every (plant, parameter, value, environment) is one run.
Costs are normalised by each environment's reference run (Table 1 values, interpretation D9) and
coloured against the plant scenario's own reference row, as the thesis does.

    [sweep]        name, description, thesis, vehicle (optional: a --vehicle mapping file,
                   relative to the sweep file: every run drives your vehicle FMU)
    [[environment]] name, label, scenario, metrics (optional: run metrics to tabulate instead
                    of the costs, e.g. the ISO weave's "torque_gradient_at_0g_Nm_per_g")
    [[plant]]      name, label, set = ["INSTANCE.PARAM=VALUE", ...]
    [[parameter]]  name, label, target = "driver.u_cc", values = [...], reference = 0.0
"""
from __future__ import annotations

import csv
import html
from dataclasses import dataclass
from pathlib import Path

from ..master import UserError
from ..nms.results.metrics import COSTS, normalised
from ..runner.outputs import dumps
from ..runner.summary import Status
from .files import OptionalKey, blame, literal, read_study, study_path, vehicle_file
from .runs import Batch, RunSpec, vehicle_record

OUTPUT_FILES = ("results.csv", "results.json", "table.md", "table.html")
FIELDS = {"sweep": {"name": str, "description": str, "thesis": str, "vehicle": OptionalKey(str, None)},
          "environment": {"name": str, "label": str, "scenario": str, "metrics": OptionalKey(list, [])},
          "plant": {"name": str, "label": str, "set": list},
          "parameter": {"name": str, "label": str, "target": str, "values": list, "reference": float}}


@dataclass
class Sweep:
    name: str
    description: str
    thesis: str
    environments: list
    plants: list
    parameters: list
    file: str = "sweep"              # the file it was read from, for errors
    vehicle: str | None = None       # a --vehicle mapping: your vehicle FMU in every run


def load(path: str) -> Sweep:
    head, lists = read_study(path, "sweep", FIELDS)
    for i, par in enumerate(lists["parameter"]):
        if not par["values"]:
            raise UserError(str(path), f"parameter[{i}].values", "is empty", "list the values to run")
        kinds = {type(v).__name__ for v in par["values"]} - ({"int"} if isinstance(par["reference"], float) else set())
        if len(kinds | {type(par["reference"]).__name__}) > 1:
            raise UserError(str(path), f"parameter[{i}].values", f"mixes {', '.join(sorted(kinds))} with a "
                            f"{type(par['reference']).__name__} reference", "give every value of one kind")
        if par["reference"] not in par["values"]:
            raise UserError(str(path), f"parameter[{i}].reference", "is not one of the values", "add it to values")
    file = study_path(path, "sweep")
    return Sweep(head["name"], head["description"], head["thesis"], lists["environment"], lists["plant"],
                 lists["parameter"], file, vehicle_file(head["vehicle"], file))


def specs(sweep: Sweep):
    """(row keys, RunSpec) for every cell, in table order."""
    for plant in sweep.plants:
        for par in sweep.parameters:
            for value in par["values"]:
                for env in sweep.environments:
                    sets = tuple(plant["set"]) + (f"{par['target']}={literal(value)}",)
                    yield (plant["name"], par["name"], value, env["name"]), RunSpec(env["scenario"], sets,
                                                                                     vehicle=sweep.vehicle)


def check(sweep: Sweep, batch: Batch):
    """Every run of the sweep checked before the first starts, a problem named by the sweep
    file's field: each environment, each plant's overrides, each parameter's target (against
    the FMUs) and its values (types against the FMU, ranges, finiteness)."""
    env0, car = sweep.environments[0]["scenario"], sweep.vehicle
    for i, e in enumerate(sweep.environments):
        blame(sweep.file, f"environment[{i}].scenario", lambda: batch.check(RunSpec(e["scenario"], vehicle=car)))
    for i, p in enumerate(sweep.plants):
        blame(sweep.file, f"plant[{i}].set", lambda: batch.check(RunSpec(env0, tuple(p["set"]), vehicle=car)))
    for i, p in enumerate(sweep.parameters):
        batch.check_target(p["target"], sweep.file, f"parameter[{i}].target", car)
        field = f"parameter[{i}].values"
        blame(sweep.file, field, lambda: batch.check(RunSpec(env0, (f"{p['target']}={literal(p['reference'])}",),
                                                             vehicle=car)))
        for v in p["values"]:                        # all of one kind (load): the ranges remain
            blame(sweep.file, field, lambda: RunSpec(env0, (f"{p['target']}={literal(v)}",)).load())


def run(sweep: Sweep, batch: Batch) -> list[dict]:
    """Tidy rows: plant, parameter, value, environment, status, J_*, P, MW, PW, TOT."""
    check(sweep, batch)
    cells = list(specs(sweep))
    metrics_of = {env["name"]: env.get("metrics") for env in sweep.environments}
    references = {env["name"]: RunSpec(env["scenario"], vehicle=sweep.vehicle) for env in sweep.environments if not env.get("metrics")}
    futures = [batch.submit(spec) for _, spec in cells]
    ref_results = {name: batch.submit(spec).result() for name, spec in references.items()}
    rows = []
    for ((plant, par, value, env), _), fut in zip(cells, futures):
        res = fut.result()
        row = {"plant": plant, "parameter": par, "value": value, "environment": env, "status": res["status"]}
        if metrics_of[env]:                         # an environment of metrics, not of costs
            row.update({k: res["metrics"].get(k) for k in metrics_of[env]} if res["status"] == Status.OK else {})
            rows.append(row)
            continue
        ref = ref_results[env]
        if res["status"] == Status.OK and ref["status"] == Status.OK:
            m = res["metrics"]
            for k in ("J_P", "J_MW", "J_PW", "cocontraction_time_factor_e"):
                row[k] = m.get(k)          # J_P: none where the driver follows an imposed angle
            row.update(normalised(m, ref["metrics"]))
        rows.append(row)
    return rows


def write(sweep: Sweep, rows: list[dict], out: Path):
    out.mkdir(parents=True, exist_ok=True)
    metrics = dict.fromkeys(k for e in sweep.environments for k in e.get("metrics") or ())
    keys = ["plant", "parameter", "value", "environment", "status", "J_P", "J_MW", "J_PW",
            "cocontraction_time_factor_e", *COSTS, *metrics]
    with open(out / "results.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k, "") for k in keys})
    (out / "results.json").write_text(dumps({"sweep": sweep.name, "thesis": sweep.thesis, "rows": rows,
                                             **vehicle_record(sweep.vehicle)}, indent=1))
    table = layout(sweep, rows)
    (out / "table.md").write_text(render_markdown(sweep, table))
    (out / "table.html").write_text(render_html(sweep, table))


def layout(sweep: Sweep, rows: list[dict]):
    """[(plant label, parameter label, value, is_ref, {env: {cost: (text, colour)}})] in table order.
    Colour: 'better' when 10 % or more below the plant scenario's reference row, 'worse' when
    10 % or more above (thesis Table 6)."""
    by = {(r["plant"], r["parameter"], r["value"], r["environment"]): r for r in rows}
    out = []
    for plant in sweep.plants:
        ref_par = sweep.parameters[0]
        for par in sweep.parameters:
            for value in par["values"]:
                cells = {}
                for env in sweep.environments:
                    r = by[(plant["name"], par["name"], value, env["name"])]
                    ref = by[(plant["name"], ref_par["name"], ref_par["reference"], env["name"])]
                    cells[env["name"]] = {c: _cell(r, ref, c) for c in columns(env)}
                out.append((plant["label"], par["label"], value, value == par["reference"], cells))
    return out


def columns(env: dict) -> list:
    """What a sweep tabulates of an environment: its metrics, else the costs."""
    return env.get("metrics") or list(COSTS)


def _cell(r, ref, cost):
    if r["status"] != Status.OK:
        return "Uncontr.", "uncontr"
    v = r[cost]
    if cost not in COSTS:                      # a metric: no better or worse without a direction
        return ("" if v is None else f"{v:.4g}"), ""
    colour = ""
    if ref["status"] == Status.OK and ref[cost] > 0:
        colour = "better" if v <= 0.9 * ref[cost] else "worse" if v >= 1.1 * ref[cost] else ""
    return f"{v:.4g}", colour


def render_markdown(sweep: Sweep, table) -> str:
    envs = sweep.environments
    head = "| scenario | variable | value | " + " | ".join(f"{e['label']} {c}" for e in envs for c in columns(e)) + " |"
    lines = [f"# {sweep.name}: {sweep.description} ({sweep.thesis})", "", *_vehicle_line(sweep),
             "Cost cells: normalised by the environment's reference run; **bold** = 10 % or more better, "
             "_italic_ = 10 % or more worse than the scenario's reference row.", "", head,
             "|" + "---|" * (3 + sum(len(columns(e)) for e in envs))]
    for plant, par, value, is_ref, cells in table:
        vals = []
        for e in envs:
            for c in columns(e):
                text, colour = cells[e["name"]][c]
                vals.append(f"**{text}**" if colour == "better" else f"_{text}_" if colour == "worse" else text)
        lines.append(f"| {plant} | {par} | {value}{' = ref' if is_ref else ''} | " + " | ".join(vals) + " |")
    return "\n".join(lines) + "\n"


def _vehicle_line(sweep: Sweep) -> list[str]:
    """The Markdown line naming a swapped vehicle (its mapping and the FMU's sha256), if any."""
    record = vehicle_record(sweep.vehicle).get("vehicle")
    return [f"Vehicle: `{record['fmu']}` through `{record['file']}` (sha256 {record['sha256']}).", ""] if record else []


def render_html(sweep: Sweep, table) -> str:
    envs = sweep.environments
    style = ("table{border-collapse:collapse;font:13px sans-serif}td,th{border:1px solid #999;padding:2px 6px;"
             "text-align:right}.better{background:#9f9}.worse{background:#f99}.uncontr{background:#ddd}")
    rows = ["<tr><th>scenario</th><th>variable</th><th>value</th>" +
            "".join(f"<th colspan={len(columns(e))}>{html.escape(e['label'])}</th>" for e in envs) + "</tr>",
            "<tr><th></th><th></th><th></th>" + "".join(f"<th>{html.escape(c)}</th>" for e in envs for c in columns(e))
            + "</tr>"]
    for plant, par, value, is_ref, cells in table:
        tds = "".join(f"<td class='{cells[e['name']][c][1]}'>{cells[e['name']][c][0]}</td>" for e in envs
                      for c in columns(e))
        rows.append(f"<tr><td>{html.escape(plant)}</td><td>{html.escape(par)}</td>"
                    f"<td>{value}{' = ref' if is_ref else ''}</td>{tds}</tr>")
    return (f"<!doctype html><meta charset=utf-8><title>{html.escape(sweep.name)}</title><style>{style}</style>"
            f"<h1>{html.escape(sweep.name)}</h1><p>{html.escape(sweep.description)} ({html.escape(sweep.thesis)})."
            " Green: 10 % or more better, red: 10 % or more worse than the scenario's reference row.</p>"
            + "".join(f"<p>{html.escape(line)}</p>" for line in _vehicle_line(sweep) if line) +
            f"<table>{''.join(rows)}</table>\n")
