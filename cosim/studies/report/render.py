"""Rendering of the report: Markdown and HTML from the results gathered by build.py."""
from __future__ import annotations

import html
from pathlib import Path

from ..claims import fmt
from . import eps
from .figures import FIGURE_RUNS

# A line per model interpretation; the full text with its reasons is docs/interpretations.md.
INTERPRETATIONS = [
    "D1: b = 1.448 m; eq. (12) state-space form", "D2: steering torque/force units made consistent with r_swr = 104.72 rad/m",
    "D3: SI units, ISO 8855 axes", "D4: the 5000 N front-axle force enters the rack path as F / e; 1 s pulse, 0.1 s edges",
    "D5: 0.16 s visual delay as a 6-stage Erlang lag on the preview output (Smith-predictor variant selectable)",
    "D6: original model: fixed reference, brain gain 1 Nm/rad", "D7: preview only = NMS driver without intrinsic, reflexes, correction",
    "D8: internal models full / 2nd order / 0th order / vehicle-only, own parameter copy",
    "D9: costs J_P, J_MW, J_PW, normalised by the Table 1 reference run; e measured in lane changes",
    "D10: ISO 3888-1 centre line, C-infinity", "D11: the torque limiter acts on the brain command only",
]


def render_markdown(r: dict) -> str:
    c = r["counts"]
    lines = ["# NMS driver model: the thesis' chapters 5-7 beside ours", "",
             f"Built in {r['wall']:.0f} s ({r['computed']} runs computed, {r['cached']} from the cache).", "",
             "## Model interpretations (docs/interpretations.md)", ""] + [f"- {x}" for x in INTERPRETATIONS] + [
             "", "## Claims", "", "| section | claim | verdict | ours | reason |", "|---|---|---|---|---|"]
    for claim, verdict, detail in r["verdicts"]:
        lines.append(f"| {claim.section} | {claim.text} | **{verdict}** | {detail} | {claim.explanation} |")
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
            lines.append(f"| {name} | {o['environment']} | {o['mood']} | {o['parameter']} | {fmt(o['optimum'])} |")
    lines += ["", "## Figures", ""] + [f"- {t}: `{p.name}`" for t, p in r["figures"].items()] + \
        [f"- `{p.name}`" for p in r["bode"]]
    lines += feel_markdown(r)
    lines += eps.markdown(r)
    return "\n".join(lines) + "\n"


def _n(x):
    return "" if x is None else f"{x:.4g}"


def _range(lo, hi, typical):
    return "" if lo is None else f"{lo:g}-{hi:g}" + (f" (typical {typical:g})" if typical else "")


def _inside(x):
    return "" if x is None else "inside" if x else "**outside**"


def feel_markdown(r: dict) -> list[str]:
    f = r["feel"]
    lines = ["", "## Steering feel: the ISO tests (beyond the thesis)", "",
             "The steering robot imposes the angle (weave 0.2 Hz at 100 km/h, amplitude found for 0.2 g; step steer "
             "to 4 m/s2; sweep 0.1-3 Hz; constant-speed circle). Table 2's car and the typical car "
             "(`scenario.parameter_set=\"typical_car\"`, nms_models/parameter_sets.py) against the published ranges:",
             "", "| weave metric | published | Table 2 | | typical car | | source |", "|---|---|---|---|---|---|---|"]
    for metric, lo, hi, typical, t2, in2, ty, inty, source in f["ranges"]:
        lines.append(f"| {metric} | {_range(lo, hi, typical)} | {_n(t2)} | {_inside(in2)} | {_n(ty)} | {_inside(inty)} | {source} |")
    lines += ["", "| test | metric | Table 2 | typical car |", "|---|---|---|---|"]
    lines += [f"| {name} | {metric} | {_n(a)} | {_n(b)} |" for name, metric, a, b in f["cars"]]
    lines += ["", "ISO 3888-1 verdicts (cones struck by the 4.7 m x 1.85 m body):", "",
              "| lane change | cones struck | verdict |", "|---|---|---|"]
    lines += [f"| {n} | {s['metrics'].get('cones_struck', '')} | {s['metrics'].get('iso3888_1', '')} |"
              for n, s in r["lane_changes"].items()]
    o = f["target"][0]
    lines += ["", f"Feel target (`optimizations/steering_feel.toml`): {o['parameter']} = {fmt(o['optimum'])} "
              f"(relative miss of the target {_n(o['cost'])}). Feel beside the costs over K_assist, b_sw, i_sw: "
              "`steering_feel/table.md`.", "", "Figures: " + ", ".join(f"`runs/{k}/{p.name}`" for k, p in f["plots"].items())
              + f", `{f['gradient_vs_pw'].name}`, `optimize_steering_feel/optimum_{o['parameter']}.png`."]
    return lines


def _v(x):
    return "Uncontr." if x is None else f"{x:.4g}"


# The HTML report's sections in order: (anchor, heading); the contents list links each
SECTIONS = (("interpretations", "Model interpretations"), ("claims", "Claims of chapters 5-7"),
            ("table6", "Table 6 beside the thesis"), ("optima", "Optima (Figs. 31-35, 37, 39, 40)"),
            ("figures", "Figures"),
            ("coupling", "Coupling error of the figure runs"), ("steering-feel", "Steering feel: the ISO tests (beyond the thesis)"),
            ("eps", "Electric power steering (beyond the thesis)"))
AGREEMENT = {"within": ("#bfb", "within 10 % of the thesis"), "outside": ("#fbb", "more than 10 % off"),
             "missing": ("#ddd", "not comparable (Uncontr. in one of the two)")}
FIGURE_CAPTIONS = {"fig24_tyres": "Fig. 24: the axle characteristics, linear (60 kN/rad) and Pacejka (Table 3), "
                                  "over the slip angle.",
                   "fig27_internal_models": "Fig. 27: the inverse internal models of interpretation D8 (full, 2nd "
                                            "order, 0th order, vehicle only): gain and phase of T_ff / theta_d.",
                   "fig38_assist": "Fig. 38: the full inverse internal model without and with power assist "
                                   "(K_assist 0 and 10)."}
STYLE = ("body{font:14px/1.45 sans-serif;max-width:1100px;margin:1em auto;padding:0 1em;color:#222}"
         "h1{font-size:1.6em}h2{border-bottom:1px solid #ccc;margin-top:2em}nav ol{columns:2}"
         "table{border-collapse:collapse;font-size:12px;margin:.5em 0}td,th{border:1px solid #999;padding:2px 5px}"
         "th{background:#eee}figure{margin:1em 0}figcaption{font-size:13px;color:#444;max-width:900px}"
         "img{max-width:100%;height:auto}.key span{padding:1px 6px;margin-right:8px;border:1px solid #999}")


def _agreement(ov, tv) -> str:
    if ov is None or tv is None:
        return "missing"
    return "within" if abs(ov - tv) <= 0.1 * abs(tv) else "outside"


def _figure(src: str, caption: str, width: int) -> str:
    return (f"<figure><img src='{html.escape(src)}' width={width} alt='{html.escape(caption)}'>"
            f"<figcaption>{html.escape(caption)}</figcaption></figure>")


def render_html(r: dict, out: Path) -> str:
    """index.html as a document: a contents list, the SECTIONS with anchors, every figure with a
    caption, Table 6 with each of our cells coloured by its agreement with the thesis."""
    esc = html.escape
    colour = {"holds": "#9f9", "does not hold": "#f99", "not comparable": "#ddd"}
    heading = dict(SECTIONS)
    parts = [f"<h1>NMS driver model: thesis chapters 5-7 beside ours</h1><p>Built in {r['wall']:.0f} s "
             f"({r['computed']} runs computed, {r['cached']} from the cache).</p><nav><h2 id='contents'>Contents</h2><ol>"]
    parts += [f"<li><a href='#{anchor}'>{esc(title)}</a></li>" for anchor, title in SECTIONS]
    parts.append(f"</ol></nav><h2 id='interpretations'>{heading['interpretations']}</h2><ul>")
    parts += [f"<li>{esc(x)}</li>" for x in INTERPRETATIONS]
    parts.append(f"</ul><p>Details: docs/interpretations.md of the repository.</p><h2 id='claims'>{heading['claims']}</h2>"
                 "<table><tr><th>section</th><th>claim</th><th>verdict</th><th>ours</th><th>reason</th></tr>")
    for claim, verdict, detail in r["verdicts"]:
        parts.append(f"<tr><td>{claim.section}</td><td>{esc(claim.text)}</td><td style='background:{colour[verdict]}'>"
                     f"{verdict}</td><td>{esc(detail)}</td><td>{esc(claim.explanation)}</td></tr>")
    c = r["counts"]
    key = "".join(f"<span style='background:{bg}'>{esc(text)}</span>" for bg, text in AGREEMENT.values())
    parts.append(f"</table><h2 id='table6'>{heading['table6']}</h2><p>{c['compared']} of {c['cells']} cells comparable; "
                 f"{c['within_10_percent']} within 10 % of the thesis; {c['trends_agree']} of {c['trends_compared']} "
                 "trends agree. <a href='table6/table.html'>Our Table 6, coloured as the thesis</a>.</p>"
                 f"<p class='key'>Ours against the thesis: {key}</p><table><tr><th>scenario</th>"
                 "<th>parameter</th><th>value</th><th>environment</th><th>cost</th><th>ours</th><th>thesis</th><th>delta</th></tr>")
    for plant, par, value, env, cost, ov, tv in r["cells"]:
        delta = f"{ov - tv:+.3g}" if ov is not None and tv is not None else ""
        bg = AGREEMENT[_agreement(ov, tv)][0]
        parts.append(f"<tr><td>{plant}</td><td>{par}</td><td>{value}</td><td>{env}</td><td>{cost}</td>"
                     f"<td style='background:{bg}'>{_v(ov)}</td><td>{_v(tv)}</td><td>{delta}</td></tr>")
    parts.append(f"</table><h2 id='optima'>{heading['optima']}</h2>")
    for name in r["optima"]:
        for png in sorted((out / f"optimize_{name}").glob("*.png")):
            parts.append(_figure(str(png.relative_to(out)), f"optimizations/{name}.toml: the optimum of "
                                 f"{png.stem.removeprefix('optimum_')} per mood and environment", 560))
    parts.append(f"<h2 id='figures'>{heading['figures']}</h2>")
    for title, png in r["figures"].items():
        runs = ", ".join(FIGURE_RUNS.get(title, ()))
        parts.append(f"<h3>{esc(title)}</h3>" + _figure(png.name, f"{title}: our runs {runs} overlaid (status in "
                                                          "the legend); angles in deg.", 640))
    for png in r["bode"]:
        parts.append(f"<h3>{esc(png.stem)}</h3>" + _figure(png.name, FIGURE_CAPTIONS.get(png.stem, png.stem), 560))
    parts.append(coupling_html(r))
    parts.append(feel_html(r, out))
    parts.append(eps.html_section(r, out))
    return (f"<!doctype html><html lang=en><meta charset=utf-8><title>NMS driver report</title><style>{STYLE}</style>"
            f"{''.join(parts)}\n")


FEEL_CAPTIONS = {"weave_loops": "ISO 13674-1 weave, the last cycles: hand torque and steering-wheel angle against "
                                "a_y, torque against angle; arrows give the direction in time.",
                 "step_response": "ISO 7401 step steer: angle, yaw rate and a_y as fractions of their steady values.",
                 "bode": "ISO 7401 frequency response: gains normalised at the lowest frequency (the legend gives "
                         "that gain), phases in deg.",
                 "circle": "ISO 4138 constant-speed circle: angle and hand torque against a_y."}


def feel_html(r: dict, out: Path) -> str:
    esc, f = html.escape, r["feel"]
    mark = {True: "inside", False: "<b style='color:#c00'>outside</b>", None: ""}
    parts = ["<h2 id='steering-feel'>Steering feel: the ISO tests (beyond the thesis)</h2><table><tr><th>weave metric</th><th>published</th>"
             "<th colspan=2>Table 2</th><th colspan=2>typical car</th><th>source</th></tr>"]
    for metric, lo, hi, typical, t2, in2, ty, inty, source in f["ranges"]:
        parts.append(f"<tr><td>{metric}</td><td>{_range(lo, hi, typical)}</td><td>{_n(t2)}</td><td>{mark[in2]}</td>"
                     f"<td>{_n(ty)}</td><td>{mark[inty]}</td><td>{esc(source)}</td></tr>")
    parts.append("</table><table><tr><th>test</th><th>metric</th><th>Table 2</th><th>typical car</th></tr>")
    parts += [f"<tr><td>{n}</td><td>{m}</td><td>{_n(a)}</td><td>{_n(b)}</td></tr>" for n, m, a, b in f["cars"]]
    parts.append("</table><p>ISO 3888-1: " + ", ".join(f"{n} {s['metrics'].get('iso3888_1', '')} "
                 f"({s['metrics'].get('cones_struck', '')} cones)" for n, s in r["lane_changes"].items()) + "</p>")
    for folder, png in f["plots"].items():
        parts.append(f"<h3>{esc(folder)}</h3>" + _figure(str(png.relative_to(out)), f"{folder}: "
                                                           f"{FEEL_CAPTIONS.get(png.stem, png.stem)}", 760))
    o = f["target"][0]
    parts.append("<h3>Feel beside the costs</h3>" + _figure(
        f["gradient_vs_pw"].name, "The weave's torque gradient at 0 g (blue, published range shaded) and the lane "
        "change's PW (red) over each chapter-7 parameter, Table 2's car and the typical car; the PW optimum of "
        "chapter 7 as a vertical line.", 900)
        + "<p><a href='steering_feel/table.html'>The steering_feel sweep</a>. Feel target: "
        f"{esc(o['parameter'])} = {fmt(o['optimum'])}.</p>"
        + _figure(f"optimize_steering_feel/optimum_{o['parameter']}.png", f"The feel target: {o['parameter']} for "
                  "a 20 Nm/g torque gradient under the lane-change cost limit.", 640))
    return "".join(parts)


def coupling_html(r: dict) -> str:
    """The coupling error indicator beside each figure run: its largest interface defect per
    macro step (of the signal's peak) and the energy residual of each power bond."""
    esc = html.escape
    rows = []
    for name, found in (r.get("coupling") or {}).items():
        if not found or not found.get("interface_defect"):
            continue
        worst, defect = max(found["interface_defect"].items(), key=lambda item: item[1]["of_peak"])
        bonds = ", ".join(f"{esc(b)} {v:.1e}" for b, v in found.get("energy_residual", {}).items())
        rows.append(f"<tr><td>{esc(name)}</td><td>{esc(worst)}</td><td>{defect['of_peak']:.1e}</td><td>{bonds}</td></tr>")
    head = f"<h2 id='coupling'>{dict(SECTIONS)['coupling']}</h2>"
    if not rows:
        return head + "<p>No figure run recorded the coupling indicator.</p>"
    return (head + "<p>The cheap indicator of every run (docs/numerics.md): the "
            "largest interface defect of linear extrapolation per macro step, of the signal's peak, and the energy "
            "residual on each power bond, of the energy through it. <code>cosim run --error-estimate</code> gives "
            "the error itself.</p><table><tr><th>run</th><th>connection</th><th>defect</th><th>energy residual</th></tr>"
            + "".join(rows) + "</table>")
