"""`cosim report [--out DIR]`: every figure, table and claim of thesis chapters 5-7 beside ours.

Runs (through the run cache and the parallel executor) the Table 6 sweep, the driver and
steering-system optimisations and the figure scenarios, draws the Bode plots of the internal
models, and writes DIR/index.html and DIR/report.md with the plots as PNG.
"""
from __future__ import annotations

import csv
import html
import time
from pathlib import Path

import numpy as np

from nms_models import parameters as P
from nms_models.internal_model import INTERNAL_MODELS, arm_steering_vehicle, make_internal_model

from . import claims, optimize, sweep
from .batch import Batch, RunSpec
from .scenario import ROOT

DATA = Path(__file__).resolve().parent / "data"
FIGURE_RUNS = {
    "Fig. 17: feed-forward step": ["ff_step", "ff_step_original"],
    "Fig. 18: 200 N on the rack": ["rack_force_inertia_only", "rack_force_intrinsic", "rack_force_reflexes", "rack_force"],
    "Fig. 20-21: double lane change, preview gains": ["dlc_80", "dlc_80_high_gain"],
    "Fig. 23: lane keeping under 5000 N": ["lane_keeping_preview_only", "lane_keeping_relaxed", "lane_keeping_cocontracted"],
    "Fig. 25: Pacejka tyres": ["dlc_80", "dlc_80_pacejka", "dlc_80_pacejka_preview_only", "dlc_80_pacejka_cocontracted"],
    "Fig. 26: tyre stiffness unknown to the driver": ["dlc_80", "dlc_80_rear_half", "dlc_80_front_half", "dlc_80_rear_sixth"],
    "Fig. 28-29: internal models": ["dlc_80", "dlc_80_im_second_order", "dlc_80_im_zeroth_order", "dlc_80_im_vehicle_only"],
}
CLAIM_RUNS = ("dlc_80", "dlc_80_pacejka", "dlc_80_front_half", "dlc_80_rear_sixth", "dlc_80_im_second_order",
              "dlc_80_im_zeroth_order", "lane_keeping_preview_only", "lane_keeping_relaxed", "lane_keeping_cocontracted")
INTERPRETATIONS = [
    "D1: b = 1.448 m; eq. (12) state-space form", "D2: steering torque/force units made consistent with r_swr = 104.72 rad/m",
    "D3: SI units, ISO 8855 axes", "D4: the 5000 N front-axle force enters the rack path as F / e; 1 s pulse, 0.1 s edges",
    "D5: 0.16 s visual delay as a 6-stage Erlang lag on the preview output (Smith-predictor variant selectable)",
    "D6: original model: fixed reference, brain gain 1 Nm/rad", "D7: preview only = NMS driver without intrinsic, reflexes, correction",
    "D8: internal models full / 2nd order / 0th order / vehicle-only, own parameter copy",
    "D9: costs J_P, J_MW, J_PW, normalised by the Table 1 reference run; e measured in lane changes",
    "D10: ISO 3888-1 centre line, C-infinity", "D11: the torque limiter acts on the brain command only",
]


def tyre_figure(out: Path) -> Path:
    """Thesis Fig. 24: the linear and the Pacejka (Table 3) axle characteristics."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from nms_models.tyres import pacejka_lateral_force
    v = P.values(P.VEHICLE)
    alpha = np.radians(np.linspace(0, 15, 300))
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(np.degrees(alpha), v["C_f"] * alpha, "r-", label="linear, C = 60 kN/rad")
    ax.plot(np.degrees(alpha), [pacejka_lateral_force(a, v["pac_B"], v["pac_C"], v["pac_D"], v["pac_E"]) for a in alpha],
            "b-", label="Pacejka, Table 3")
    ax.set(xlabel="slip angle [deg]", ylabel="axle lateral force [N]", title="Fig. 24: tyre characteristics")
    ax.grid(alpha=.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "fig24_tyres.png", dpi=110)
    plt.close(fig)
    return out / "fig24_tyres.png"


def bode_figures(out: Path) -> list[Path]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    arm = {k: P.DRIVER[k].value for k in ("J_arm", "K_cont", "B_cont", "f_act", "beta_act")}
    w = np.logspace(-1, 3, 300)
    files = []
    for name, cases in (("fig27_internal_models.png", [(k, {}) for k in INTERNAL_MODELS]),
                        ("fig38_assist.png", [("K_assist = 0", {"K_assist": 0.0}), ("K_assist = 10", {"K_assist": 10.0})])):
        fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
        for label, change in cases:
            plant = {**P.values(P.STEERING), **P.values(P.VEHICLE), **change}
            kind = label if label in INTERNAL_MODELS else "full"
            im = make_internal_model(kind, arm_steering_vehicle(**arm, **plant), 100.0, plant)
            H = im.frequency_response(w)[0, 0]
            a1.loglog(w, np.abs(H), label=label)
            a2.semilogx(w, np.degrees(np.unwrap(np.angle(H))), label=label)
        a1.set(ylabel="|T_ff / theta_d| [Nm/rad]", title=f"inverse internal models ({name.split('_')[0]})")
        a2.set(xlabel="frequency [rad/s]", ylabel="phase [deg]")
        for a in (a1, a2):
            a.grid(alpha=.3, which="both")
            a.legend(fontsize=8)
        fig.tight_layout()
        files.append(out / name)
        fig.savefig(files[-1], dpi=110)
        plt.close(fig)
    return files


def figure_runs(out: Path, fmu_dir: Path) -> dict:
    """Time series of the figure scenarios, plotted as overlays (one PNG per thesis figure)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from . import runner, scenario
    data, files = {}, {}
    for names in FIGURE_RUNS.values():
        for name in names:
            if name not in data:
                d = out / "runs" / name
                summary = runner.run(scenario.load(name), d, fmu_dir=fmu_dir, plots=False, normalise=False)
                table = np.genfromtxt(d / "results.csv", delimiter=",", names=True, deletechars="")
                data[name] = (summary, {n: table[n] for n in table.dtype.names})
    for title, names in FIGURE_RUNS.items():
        path_like = any(n.startswith(("dlc", "lane")) for n in names)
        fig, axes = plt.subplots(2, 1, figsize=(8, 6))
        for name in names:
            summary, d = data[name]
            label = f"{name} ({summary['status']})"
            if path_like:
                axes[0].plot(d["vehicle.X"], d["vehicle.Y"], label=label)
                axes[1].plot(d["time"], d["driver.T_intrinsic"] if "28" in title else d["vehicle.ay"] / 9.81, label=label)
            else:
                axes[0].plot(d["time"], d["steering.sw_angle"], label=label)
                axes[1].plot(d["time"], d["driver.T_hand"], label=label)
        if path_like:
            axes[0].set(xlabel="X [m]", ylabel="Y [m]")
            axes[1].set(xlabel="time [s]", ylabel="T_intrinsic [Nm]" if "28" in title else "a_y [g]")
        else:
            axes[0].set(xlabel="time [s]", ylabel="steering-wheel angle [rad]")
            axes[1].set(xlabel="time [s]", ylabel="T_hand [Nm]")
        for a in axes:
            a.grid(alpha=.3)
            a.legend(fontsize=7)
        axes[0].set_title(title)
        fig.tight_layout()
        files[title] = out / (title.split(":")[0].replace(" ", "").replace(".", "").lower() + ".png")
        fig.savefig(files[title], dpi=100)
        plt.close(fig)
    return files


def thesis_table6() -> dict:
    rows = {}
    with open(DATA / "thesis_table6.csv") as f:
        for r in csv.DictReader(f):
            for env, prefix in (("lane_change", "lane_change_"), ("disturbance", "disturbance_")):
                rows[(r["scenario"], r["parameter"], float(r["value"]), env)] = \
                    {c: (None if r[prefix + c] == "Uncontr." else float(r[prefix + c])) for c in sweep.COSTS}
    return rows


def compare_table6(rows: list[dict]) -> tuple[list, dict]:
    """Ours beside the thesis per cell; counts of cells within 10 % and of agreeing trends."""
    theirs = thesis_table6()
    cells, within, compared, trends, trend_total = [], 0, 0, 0, 0
    ours = {(r["plant"], r["parameter"], r["value"], r["environment"]): r for r in rows}
    for key, t in theirs.items():
        o = ours.get(key)
        for c in sweep.COSTS:
            ov = o.get(c) if o and o["status"] == "ok" else None
            tv = t[c]
            if ov is not None and tv is not None:
                compared += 1
                within += abs(ov - tv) <= 0.1 * abs(tv)
            cells.append((*key, c, ov, tv))
    # trends: direction of each non-reference value against the plant's reference row
    for (plant, par, value, env), t in theirs.items():
        ref_key = next(k for k in theirs if k[0] == plant and k[1] == par and k[3] == env and _is_ref(par, k[2]))
        if _is_ref(par, value):
            continue
        for c in sweep.COSTS:
            o, oref = ours.get((plant, par, value, env)), ours.get(ref_key)
            if not (o and oref and o["status"] == oref["status"] == "ok" and t[c] is not None and theirs[ref_key][c] is not None):
                continue
            trend_total += 1
            trends += np.sign(o[c] - oref[c]) == np.sign(t[c] - theirs[ref_key][c])
    return cells, {"cells": len(cells), "compared": compared, "within_10_percent": int(within),
                   "trends_compared": trend_total, "trends_agree": int(trends)}


def _is_ref(par, value):
    return {"u_cc": 0.0, "u_spin": 0.0, "T_prev": 0.2, "P_psi": 13.0, "P_y": 1.6}[par] == value


def build(out: Path, fmu_dir: Path, batch: Batch) -> dict:
    t0 = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    table6 = sweep.load(str(ROOT / "sweeps" / "table6.toml"))
    rows = sweep.run(table6, batch)
    sweep.write(table6, rows, out / "table6")
    optima = {}
    for name in ("driver", "steering"):
        spec = optimize.load(str(ROOT / "optimizations" / f"{name}.toml"))
        optima[name] = optimize.run(spec, batch)
        optimize.write(spec, optima[name], out / f"optimize_{name}")
    runs = dict(zip(CLAIM_RUNS, batch.run([RunSpec(n) for n in CLAIM_RUNS])))
    results = {"table6": rows, "optima": optima, "runs": runs}
    verdicts = []
    for c in claims.CLAIMS:
        try:
            v, detail = c.check(results)
        except KeyError as err:
            v, detail = "not comparable", f"missing result {err}"
        verdicts.append((c, v, detail, claims.EXPLANATIONS.get(f"{c.section}|{c.text}", "")))
    bode = [tyre_figure(out)] + bode_figures(out)
    figures = figure_runs(out, fmu_dir)
    cells, counts = compare_table6(rows)
    wall = time.perf_counter() - t0
    report = {"verdicts": verdicts, "counts": counts, "cells": cells, "optima": optima, "bode": bode,
              "figures": figures, "wall": wall, "computed": batch.computed, "cached": batch.cached}
    (out / "report.md").write_text(render_markdown(report))
    (out / "index.html").write_text(render_html(report, out))
    return report


def render_markdown(r: dict) -> str:
    c = r["counts"]
    lines = ["# NMS driver model: the thesis' chapters 5-7 beside ours", "",
             f"Built in {r['wall']:.0f} s ({r['computed']} runs computed, {r['cached']} from the cache).", "",
             "## Model interpretations (SPEC.md)", ""] + [f"- {x}" for x in INTERPRETATIONS] + [
             "", "## Claims", "", "| section | claim | verdict | ours | reason |", "|---|---|---|---|---|"]
    for claim, verdict, detail, why in r["verdicts"]:
        lines.append(f"| {claim.section} | {claim.text} | **{verdict}** | {detail} | {why} |")
    lines += ["", "## Table 6", "",
              f"{c['compared']} of {c['cells']} cells comparable (both computed); {c['within_10_percent']} agree within "
              f"10 %; {c['trends_agree']} of {c['trends_compared']} trends (direction against the reference row) agree. "
              "Ours: `table6/table.md`.", "", "| scenario | parameter | value | environment | cost | ours | thesis | delta |",
              "|---|---|---|---|---|---|---|---|"]
    for plant, par, value, env, cost, ov, tv in r["cells"]:
        delta = f"{ov - tv:+.3g}" if ov is not None and tv is not None else ""
        lines.append(f"| {plant} | {par} | {value} | {env} | {cost} | {_v(ov)} | {_v(tv)} | {delta} |")
    lines += ["", "## Optima (Figs. 31-35, 37, 39, 40)", "",
              "The optima the thesis states in words are the claims above; every optimum of ours:", "",
              "| set | environment | mood | parameter | optimum |",
              "|---|---|---|---|---|"]
    for name, rows in r["optima"].items():
        for o in rows:
            lines.append(f"| {name} | {o['environment']} | {o['mood']} | {o['parameter']} | {claims._fmt(o['optimum'])} |")
    lines += ["", "## Figures", ""] + [f"- {t}: `{p.name}`" for t, p in r["figures"].items()] + \
        [f"- `{p.name}`" for p in r["bode"]]
    return "\n".join(lines) + "\n"


def _v(x):
    return "Uncontr." if x is None else f"{x:.4g}"


def render_html(r: dict, out: Path) -> str:
    esc = html.escape
    colour = {"holds": "#9f9", "does not hold": "#f99", "not comparable": "#ddd"}
    parts = [f"<h1>NMS driver model: thesis chapters 5-7 beside ours</h1><p>Built in {r['wall']:.0f} s "
             f"({r['computed']} runs computed, {r['cached']} from the cache).</p><h2>Model interpretations</h2><ul>"]
    parts += [f"<li>{esc(x)}</li>" for x in INTERPRETATIONS]
    parts.append("</ul><h2>Claims</h2><table><tr><th>section</th><th>claim</th><th>verdict</th><th>ours</th><th>reason</th></tr>")
    for claim, verdict, detail, why in r["verdicts"]:
        parts.append(f"<tr><td>{claim.section}</td><td>{esc(claim.text)}</td><td style='background:{colour[verdict]}'>"
                     f"{verdict}</td><td>{esc(detail)}</td><td>{esc(why)}</td></tr>")
    c = r["counts"]
    parts.append(f"</table><h2>Table 6</h2><p>{c['compared']} of {c['cells']} cells comparable; {c['within_10_percent']} "
                 f"within 10 % of the thesis; {c['trends_agree']} of {c['trends_compared']} trends agree. "
                 "<a href='table6/table.html'>Our Table 6, coloured as the thesis</a>.</p><table><tr><th>scenario</th>"
                 "<th>parameter</th><th>value</th><th>environment</th><th>cost</th><th>ours</th><th>thesis</th><th>delta</th></tr>")
    for plant, par, value, env, cost, ov, tv in r["cells"]:
        delta = f"{ov - tv:+.3g}" if ov is not None and tv is not None else ""
        parts.append(f"<tr><td>{plant}</td><td>{par}</td><td>{value}</td><td>{env}</td><td>{cost}</td>"
                     f"<td>{_v(ov)}</td><td>{_v(tv)}</td><td>{delta}</td></tr>")
    parts.append("</table><h2>Optima</h2>")
    for name in r["optima"]:
        for png in sorted((out / f"optimize_{name}").glob("*.png")):
            parts.append(f"<img src='{png.relative_to(out)}' width=560>")
    parts.append("<h2>Figures</h2>")
    for title, png in r["figures"].items():
        parts.append(f"<h3>{esc(title)}</h3><img src='{png.name}' width=640>")
    for png in r["bode"]:
        parts.append(f"<h3>{esc(png.stem)}</h3><img src='{png.name}' width=560>")
    style = "table{border-collapse:collapse;font:12px sans-serif}td,th{border:1px solid #999;padding:2px 5px}"
    return f"<!doctype html><meta charset=utf-8><title>NMS driver report</title><style>{style}</style>{''.join(parts)}\n"
