"""`cosim feel [--vehicle MAP] --out DIR`: the steering-feel page of one car.

The ISO tests of docs/steering_feel.md (weave, step steer, frequency response, steady-state
circle; the steering robot steers) and the 80 km/h lane change with its cone strikes (the NMS
driver steers) are run on the car under test: your vehicle FMU through its mapping, or without
--vehicle the built-in bicycle with the --set values given. Each metric stands beside the
published ranges (nms/feel/analyses.PUBLISHED_RANGES) and beside the same test of Table 2's
bicycle and of the typical car (report/steering_feel.py picks the metrics); the lane change
gives the driver's costs, also as ratios over Table 2's car (P, MW, PW, TOT). A swapped car's
identified parameters, its measured speed and its FMU's sha256 come from the runs' summaries.

Every run goes through the run cache; a swapped car is identified once per speed in this
process (a progress line on a terminal), before the runs start. DIR gets index.html, feel.md
and runs/CAR-TEST/ (results.csv, summary.json, the plots) per run.
"""
from __future__ import annotations

import html
from pathlib import Path

from nms_models.parameters import VEHICLE
from nms_models.parameter_sets import PARAMETER_SETS

from ..nms.feel.analyses import PUBLISHED_RANGES
from ..nms.results.metrics import COSTS, normalised
from ..nms.results.plots import FEEL_FILES, RUN_PLOTS
from ..nms.vehicles.mapping import BICYCLE
from ..runner.summary import Status
from .report.steering_feel import CAR_METRICS, FEEL_METRICS, TYPICAL
from .runs import Batch, RunSpec

OUTPUT_FILES = ("index.html", "feel.md", "runs")
LANE_CHANGE = "dlc_80"
TESTS = ("weave_100", *CAR_METRICS, LANE_CHANGE)             # the ISO tests, then the lane change
CARS = ("yours", "table2", "typical_car")                    # the car under test, then the two it stands beside
CAR_LABELS = {"table2": "Table 2", "typical_car": "typical car"}
LANE_CHANGE_METRICS = ("cones_struck", "iso3888_1", "max_abs_lateral_error_m", "max_abs_T_hand_Nm", "max_abs_ay_g",
                       "J_P", "J_MW", "J_PW")


def specs(vehicle: str | None, sets: tuple, tests: tuple) -> dict:
    """(car, test) -> RunSpec: the car under test with its --vehicle and --set, the two others
    as shipped."""
    out = {}
    for test in tests:
        out["yours", test] = RunSpec(test, tuple(sets), vehicle=vehicle)
        out["table2", test] = RunSpec(test)
        out["typical_car", test] = RunSpec(test, (TYPICAL,))
    return out


def run(vehicle: str | None, sets: tuple, batch: Batch, out: Path, tests: tuple | None = None) -> dict:
    """Every run of the tests (default TESTS) into out/runs, checked first (a swapped car
    identified there, once per speed); what the page shows."""
    tests = tuple(tests or TESTS)
    jobs = specs(vehicle, sets, tests)
    for spec in jobs.values():
        batch.check(spec)
    first = {}                      # one run per distinct spec: without --vehicle and --set, yours is Table 2's
    for job, spec in jobs.items():
        first.setdefault(spec, job)
    summaries = dict(zip(first, batch.run_into([(spec, out / "runs" / "-".join(job), True)
                                                for spec, job in first.items()])))
    runs = {job: summaries[spec] for job, spec in jobs.items()}
    folders = {job: out / "runs" / "-".join(first[spec]) for job, spec in jobs.items()}
    return {"vehicle": vehicle, "sets": list(sets), "tests": list(tests), "runs": runs, "folders": folders,
            "car": car_rows(runs, tests), "weave": weave_rows(runs) if "weave_100" in tests else [],
            "handling": handling_rows(runs, tests), "lane_change": lane_change_rows(runs) if LANE_CHANGE in tests else [],
            "identified": identified_rows(runs, tests)}


def _metric(s, name):
    """A run's metric, or its status when the run is not ok."""
    return s.metrics.get(name) if s.status is Status.OK else s.status.value


def weave_rows(runs: dict) -> list[tuple]:
    """(metric, published low, high, typical, source, {car: (value, inside?)}) of the weave."""
    rows = []
    for metric in FEEL_METRICS:
        lo, hi, typical, source = PUBLISHED_RANGES.get(metric, (None, None, None, ""))
        cells = {}
        for car in CARS:
            value = _metric(runs[car, "weave_100"], metric)
            number = isinstance(value, float)
            cells[car] = (value, (lo <= value <= hi) if lo is not None and number else None)
        rows.append((metric, lo, hi, typical, source, cells))
    return rows


def handling_rows(runs: dict, tests) -> list[tuple]:
    """(test, metric, {car: value}) of the step steer, frequency response and circle."""
    return [(test, metric, {car: _metric(runs[car, test], metric) for car in CARS})
            for test, metrics in CAR_METRICS.items() if test in tests for metric in metrics]


def lane_change_rows(runs: dict) -> list[tuple]:
    """(metric, {car: value}) of the lane change: cone strikes, the driver's costs, and the
    costs as ratios over Table 2's car (P, MW, PW, TOT: 1 is Table 2's effort)."""
    rows = [(m, {car: _metric(runs[car, LANE_CHANGE], m) for car in CARS}) for m in LANE_CHANGE_METRICS]
    ref = runs["table2", LANE_CHANGE]
    ratios = {car: (normalised(runs[car, LANE_CHANGE].metrics, ref.metrics)
                    if runs[car, LANE_CHANGE].status is Status.OK and ref.status is Status.OK else {}) for car in CARS}
    return rows + [(f"{c} (over Table 2's car)", {car: ratios[car].get(c) for car in CARS}) for c in COSTS]


def car_rows(runs: dict, tests) -> dict:
    """What the car under test is: a swapped vehicle's FMU, its sha256, model and mapping (from
    a run's summary), or the built-in bicycle with its vehicle parameters."""
    s = runs["yours", tests[0]]
    v = s.get("vehicle")
    if v is not None:
        return {"model": v["model_name"], "fmu": v["fmu"], "sha256": v["sha256"], "mapping": v["file"],
                "generation_tool": v["generation_tool"], "axes": v["axes"]}
    return {"model": "VehicleBicycle (built in)", "fmu": s["fmus"]["vehicle"]["file"],
            "sha256": s["fmus"]["vehicle"]["sha256"], "mapping": None, "parameters": s["parameters"]["vehicle"]}


def identified_rows(runs: dict, tests) -> list[tuple]:
    """(parameter, unit, {speed: identified}, Table 2, typical car) of a swapped car, one
    identification per speed of the tests (the measured speed first); [] for the built-in car."""
    found = {}
    for test in tests:
        v = runs["yours", test].get("vehicle")
        if v is not None:
            speed = v["speed"]
            found.setdefault(f"{speed['run_m_s'] * 3.6:.4g} km/h", (v["identified"], speed))
    if not found:
        return []
    typical = PARAMETER_SETS["typical_car"].values["vehicle"]
    rows = [("speed (measured, dX/dt)", "m/s", {k: s["measured_m_s"] for k, (_, s) in found.items()}, None, None)]
    rows += [(k, VEHICLE[k].unit, {name: i["parameters"][k] for name, (i, _) in found.items()}, VEHICLE[k].value,
              typical.get(k, VEHICLE[k].value)) for k in BICYCLE[1:]]
    rows += [(f"fit VAF {k}", "", {name: i["vaf"][k] for name, (i, _) in found.items()}, None, None)
             for k in ("yaw_rate", "ay")]
    return rows


def plots(page: dict, out: Path) -> list[tuple[str, Path]]:
    """(title, file relative to out) of the car under test's plots: each ISO test's, the lane
    change's path and steering feel."""
    files = []
    for test in page["tests"]:
        s, folder = page["runs"]["yours", test], page["folders"]["yours", test]
        analysis = s.get("experiment", {}).get("analysis")
        names = [FEEL_FILES[analysis]] if analysis else [RUN_PLOTS["path"], RUN_PLOTS["steering_feel"]]
        files += [(f"{test}: {n}", (folder / n).relative_to(out)) for n in names if (folder / n).is_file()]
    return files


HEADLINE = (("weave_100", "torque_gradient_at_0g_Nm_per_g", "Nm/g"),
            ("weave_100", "steering_sensitivity_g_per_100deg", "g/100 deg"),
            ("step_steer_80", "steady_yaw_rate_gain_deg_s_per_100deg", "deg/s per 100 deg"),
            ("freq_response_80", "yaw_rate_bandwidth_Hz", "Hz"),
            ("steady_state_circle", "understeer_gradient_deg_per_g", "deg/g"),
            (LANE_CHANGE, "cones_struck", ""), (LANE_CHANGE, "TOT (over Table 2's car)", ""))


def headline(page: dict) -> list[str]:
    """A line per headline metric of the tests run: yours, Table 2's, the typical car's."""
    values = {(t, m): v for t, m, v in page["handling"]}
    values.update({("weave_100", m): {c: cells[c][0] for c in CARS} for m, *_, cells in page["weave"]})
    values.update({(LANE_CHANGE, m): v for m, v in page["lane_change"]})
    return [f"{test} {metric}: {_v(v['yours'])}{' ' + unit if unit else ''} (Table 2 {_v(v['table2'])}, "
            f"typical car {_v(v['typical_car'])})" for test, metric, unit in HEADLINE
            if (v := values.get((test, metric))) is not None]


# -- rendering ---------------------------------------------------------------------------------

def _v(x) -> str:
    if x is None:
        return ""
    return f"{x:.4g}" if isinstance(x, float) else str(x)


def _inside(flag) -> str:
    return "" if flag is None else "inside" if flag else "**outside**"


def _range(lo, hi, typical) -> str:
    return "" if lo is None else f"{lo:g}-{hi:g}" + (f" (typical {typical:g})" if typical else "")


STEERING_NOTE = ("The steering system is ours (SteeringSystem) with Table 2's values unless --set steering.* "
                 "changes them: the steering torque and its on-centre feel are mostly the steering's (the typical "
                 "car's e = 3, i_sw = 17, b_r, K_assist put its weave inside the published ranges), the yaw and "
                 "lateral responses, the understeer and the lane change mostly the car's.")


def _title(page: dict) -> str:
    car = page["car"]
    return f"Steering feel of {car['model']}" + (f" ({Path(car['fmu']).name})" if car["mapping"] else "")


def _car_lines(page: dict) -> list[str]:
    car = page["car"]
    lines = [f"- FMU: `{car['fmu']}`, sha256 `{car['sha256']}`"]
    if car["mapping"]:
        lines += [f"- mapping: `{car['mapping']}` ({car['axes']} axes; generated by {car['generation_tool']})"]
    else:
        lines += ["- vehicle parameters: " + ", ".join(f"{k} = {_v(v)}" for k, v in sorted(car["parameters"].items())
                                                      if k in BICYCLE or k == "tyre_model")]
    lines += [f"- --set: {', '.join(f'`{s}`' for s in page['sets'])}" if page["sets"] else "- --set: none"]
    return lines


def render_markdown(page: dict, out: Path) -> str:
    lines = [f"# {_title(page)}", "", *_car_lines(page), "",
             "The steering robot steers the ISO tests (docs/steering_feel.md); the NMS driver the lane change. "
             "Beside each metric: the published range, Table 2's bicycle and the typical car "
             "(`scenario.parameter_set=\"typical_car\"`).", "", STEERING_NOTE, ""]
    if page["identified"]:
        speeds = list(page["identified"][0][2])
        lines += ["## The car's identified parameters (equivalent linear bicycle, `cosim identify`)", "",
                  "| parameter | unit | " + " | ".join(speeds) + " | Table 2 | typical car |",
                  "|---|---|" + "---|" * (len(speeds) + 2)]
        lines += [f"| {k} | {u} | " + " | ".join(_v(by[s]) for s in speeds) + f" | {_v(t2)} | {_v(ty)} |"
                  for k, u, by, t2, ty in page["identified"]]
        lines.append("")
    if page["weave"]:
        lines += ["## ISO 13674-1 weave (100 km/h, 0.2 Hz, 0.2 g)", "",
                  "| metric | published | yours | | Table 2 | | typical car | | source |", "|---|---|---|---|---|---|---|---|---|"]
        for metric, lo, hi, typical, source, cells in page["weave"]:
            lines.append(f"| {metric} | {_range(lo, hi, typical)} | "
                         + " | ".join(f"{_v(cells[c][0])} | {_inside(cells[c][1])}" for c in CARS) + f" | {source} |")
        lines.append("")
    if page["handling"]:
        lines += ["## Step steer, frequency response, steady-state circle (80 km/h)", "",
                  "| test | metric | yours | Table 2 | typical car |", "|---|---|---|---|---|"]
        lines += [f"| {t} | {m} | " + " | ".join(_v(v[c]) for c in CARS) + " |" for t, m, v in page["handling"]]
        lines.append("")
    if page["lane_change"]:
        lines += ["## ISO 3888-1 lane change at 80 km/h: cones struck and the driver's costs", "",
                  "| metric | yours | Table 2 | typical car |", "|---|---|---|---|"]
        lines += [f"| {m} | " + " | ".join(_v(v[c]) for c in CARS) + " |" for m, v in page["lane_change"]]
        lines.append("")
    lines += ["## Plots", ""] + [f"- {title}: `{path}`" for title, path in plots(page, out)]
    lines += ["", "Every run's results.csv, summary.json and plots: `runs/CAR-TEST/`."]
    return "\n".join(lines) + "\n"


def render_html(page: dict, out: Path) -> str:
    esc = html.escape
    mark = {True: "inside", False: "<b style='color:#c00'>outside</b>", None: ""}
    parts = [f"<h1>{esc(_title(page))}</h1><ul>"]
    parts += [f"<li>{esc(line[2:]).replace('`', '')}</li>" for line in _car_lines(page)]
    parts.append("</ul><p>The steering robot steers the ISO tests; the NMS driver the lane change. Beside each metric: "
                 f"the published range, Table 2's bicycle and the typical car.</p><p>{esc(STEERING_NOTE)}</p>")
    if page["identified"]:
        speeds = list(page["identified"][0][2])
        parts.append("<h2>The car's identified parameters</h2><table><tr><th>parameter</th><th>unit</th>"
                     + "".join(f"<th>{esc(s)}</th>" for s in speeds) + "<th>Table 2</th><th>typical car</th></tr>")
        parts += [f"<tr><td>{esc(k)}</td><td>{esc(u)}</td>" + "".join(f"<td>{_v(by[s])}</td>" for s in speeds)
                  + f"<td>{_v(t2)}</td><td>{_v(ty)}</td></tr>" for k, u, by, t2, ty in page["identified"]]
        parts.append("</table>")
    if page["weave"]:
        parts.append("<h2>ISO 13674-1 weave</h2><table><tr><th>metric</th><th>published</th><th colspan=2>yours</th>"
                     "<th colspan=2>Table 2</th><th colspan=2>typical car</th><th>source</th></tr>")
        for metric, lo, hi, typical, source, cells in page["weave"]:
            parts.append(f"<tr><td>{metric}</td><td>{_range(lo, hi, typical)}</td>"
                         + "".join(f"<td>{esc(_v(cells[c][0]))}</td><td>{mark[cells[c][1]]}</td>" for c in CARS)
                         + f"<td>{esc(source)}</td></tr>")
        parts.append("</table>")
    for title, rows in (("Step steer, frequency response, steady-state circle", page["handling"]),
                        ("ISO 3888-1 lane change: cones struck and the driver's costs", page["lane_change"])):
        if rows:
            parts.append(f"<h2>{title}</h2><table><tr><th>metric</th><th>yours</th><th>Table 2</th><th>typical car</th></tr>")
            parts += [f"<tr><td>{esc(' '.join(r[:-1]))}</td>" + "".join(f"<td>{esc(_v(r[-1][c]))}</td>" for c in CARS)
                      + "</tr>" for r in rows]
            parts.append("</table>")
    parts.append("<h2>Plots</h2>")
    parts += [f"<h3>{esc(title)}</h3><img src='{path.as_posix()}' width=760>" for title, path in plots(page, out)]
    style = "table{border-collapse:collapse;font:12px sans-serif}td,th{border:1px solid #999;padding:2px 5px}"
    return f"<!doctype html><meta charset=utf-8><title>{esc(_title(page))}</title><style>{style}</style>{''.join(parts)}\n"


def write(page: dict, out: Path):
    (out / "feel.md").write_text(render_markdown(page, out))
    (out / "index.html").write_text(render_html(page, out))
