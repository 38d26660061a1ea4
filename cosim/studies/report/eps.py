"""The report's EPS section (beyond the thesis), beside the linear assist's steering feel: the
weave of the EPS car (nms_models/parameter_sets.py "eps_car") against the published ranges, at
two weave frequencies beside the typical car's viscous rack (friction's hysteresis keeps its
width, a damping's halves), boost curves of no and of strong assist, the lane change and lane
keeping with the EPS car beside Table 2's and the typical car's, and the boost-curve
optimisation (optimizations/eps_boost.toml)."""
from __future__ import annotations

import html
from pathlib import Path

from ... import resources
from ...nms.feel.analyses import PUBLISHED_RANGES
from ...runner.summary import Status
from .. import optimize
from ..runs import Batch, RunSpec

EPS = 'scenario.parameter_set="eps_car"'
TYPICAL = 'scenario.parameter_set="typical_car"'


def _curve(name: str) -> str:
    return f'steering.boost_curve="{resources.SCENARIOS / name}"'


# (folder under runs/, scenario, --set, what it shows)
EPS_RUNS = (
    ("weave_100-eps_car", "weave_100", (EPS,), "EPS car, 0.2 Hz"),
    ("weave_100_slow-eps_car", "weave_100_slow", (EPS,), "EPS car, 0.1 Hz"),
    ("weave_100-typical_car", "weave_100", (TYPICAL,), "typical car (viscous rack), 0.2 Hz"),
    ("weave_100_slow-typical_car", "weave_100_slow", (TYPICAL,), "typical car (viscous rack), 0.1 Hz"),
    ("weave_100-eps_no_assist", "weave_100", (EPS, _curve("eps_boost_none.csv")), "EPS car, no assist"),
    ("weave_100-eps_strong_assist", "weave_100", (EPS, _curve("eps_boost_strong.csv")), "EPS car, twice the assist"),
)
WEAVE_METRICS = ("torque_gradient_at_0g_Nm_per_g", "torque_at_0g_Nm", "torque_at_0deg_Nm",
                 "steering_sensitivity_g_per_100deg", "angle_hysteresis_at_0g_deg")
# the driver's manoeuvres, each with the three cars
MANOEUVRES = ("dlc_80", "lane_keeping_20")
CARS = (("Table 2", ()), ("typical car", (TYPICAL,)), ("EPS car", (EPS,)))
COSTS = ("P", "MW", "PW", "TOT", "max_abs_T_hand_Nm")


def build(out: Path, batch: Batch) -> dict:
    summaries = batch.run_into([(RunSpec(name, sets), out / "runs" / folder, True)
                                for folder, name, sets, _ in EPS_RUNS])
    weaves = {folder: (label, s) for (folder, _, _, label), s in zip(EPS_RUNS, summaries)}
    specs = [(m, car, RunSpec(m, sets)) for m in MANOEUVRES for car, sets in CARS]
    manoeuvres = [(m, car, s) for (m, car, _), s in zip(specs, batch.run([spec for _, _, spec in specs]))]
    target = optimize.load(str(resources.OPTIMIZATIONS / "eps_boost.toml"))
    optima = optimize.run(target, batch)
    optimize.write(target, optima, out / "optimize_eps_boost")
    return {"weaves": weaves, "manoeuvres": manoeuvres, "optima": optima}


def _n(x):
    return "" if x is None else f"{x:.3g}"


def _metrics(summary) -> dict:
    """The metrics of a run that is ok: a RunSummary (Batch.run_into) or a cached result, a plain
    dict with the status as its string (Batch.run); Status is a str-Enum, so both compare."""
    return summary["metrics"] if summary["status"] == Status.OK else {}


def weave_rows(section: dict) -> list[tuple]:
    """(label, metric values...) per weave run, then the published ranges."""
    rows = [(label, *(_metrics(s).get(m) for m in WEAVE_METRICS)) for label, s in section["weaves"].values()]
    ranges = [PUBLISHED_RANGES.get(m) for m in WEAVE_METRICS]
    rows.append(("published", *(f"{r[0]:g}-{r[1]:g}" if r else "" for r in ranges)))
    return rows


def manoeuvre_rows(section: dict) -> list[tuple]:
    return [(m, car, *(_metrics(s).get(c) for c in COSTS)) for m, car, s in section["manoeuvres"]]


def markdown(r: dict) -> list[str]:
    section = r.get("eps")
    if section is None:
        return []
    lines = ["", "## Electric power steering (beyond the thesis)", "",
             "`eps_car`: torsion bar, boost curve, assist motor and Dahl friction (docs/steering_feel.md).", "",
             "| weave | " + " | ".join(WEAVE_METRICS) + " |", "|---" * (len(WEAVE_METRICS) + 1) + "|"]
    lines += ["| " + " | ".join(x if isinstance(x, str) else _n(x) for x in row) + " |" for row in weave_rows(section)]
    lines += ["", "| manoeuvre | car | " + " | ".join(COSTS) + " |", "|---" * (len(COSTS) + 2) + "|"]
    lines += ["| " + " | ".join(x if isinstance(x, str) else _n(x) for x in row) + " |" for row in manoeuvre_rows(section)]
    lines += ["", "Boost-curve optimisation (`optimizations/eps_boost.toml`): " + ", ".join(
        f"{o['parameter']} = {_n(o['optimum']) if isinstance(o['optimum'], float) else o['optimum']}"
        for o in section["optima"]) + "; `optimize_eps_boost/`."]
    return lines


def html_section(r: dict, out: Path) -> str:
    section = r.get("eps")
    head = "<h2 id='eps'>Electric power steering (beyond the thesis)</h2>"
    if section is None:
        return head + "<p>Not computed in this report.</p>"
    esc = html.escape

    def table(header, rows):
        cells = "".join(f"<th>{esc(h)}</th>" for h in header)
        body = "".join("<tr>" + "".join(f"<td>{esc(x if isinstance(x, str) else _n(x))}</td>" for x in row) + "</tr>"
                       for row in rows)
        return f"<table><tr>{cells}</tr>{body}</table>"
    parts = [head,
             table(("weave", *WEAVE_METRICS), weave_rows(section)),
             table(("manoeuvre", "car", *COSTS), manoeuvre_rows(section))]
    for png in sorted((out / "optimize_eps_boost").glob("*.png")):
        parts.append(f"<figure><img src='{png.relative_to(out)}' width=640><figcaption>optimizations/eps_boost.toml: "
                     f"the optimum of {esc(png.stem.removeprefix('optimum_'))} for the torque-gradient target under "
                     "the driver-cost limit</figcaption></figure>")
    return "".join(parts)
