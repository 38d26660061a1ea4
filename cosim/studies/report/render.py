"""Rendering of the report: Markdown and HTML from the results gathered by build.py."""
from __future__ import annotations

import html
from pathlib import Path

from ..claims import fmt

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
    return "\n".join(lines) + "\n"


def _v(x):
    return "Uncontr." if x is None else f"{x:.4g}"


def render_html(r: dict, out: Path) -> str:
    esc = html.escape
    colour = {"holds": "#9f9", "does not hold": "#f99", "not comparable": "#ddd"}
    parts = [f"<h1>NMS driver model: thesis chapters 5-7 beside ours</h1><p>Built in {r['wall']:.0f} s "
             f"({r['computed']} runs computed, {r['cached']} from the cache).</p><h2>Model interpretations</h2><ul>"]
    parts += [f"<li>{esc(x)}</li>" for x in INTERPRETATIONS]
    parts.append("</ul><p>Details: docs/interpretations.md of the repository.</p><h2>Claims</h2><table><tr><th>section</th><th>claim</th><th>verdict</th><th>ours</th><th>reason</th></tr>")
    for claim, verdict, detail in r["verdicts"]:
        parts.append(f"<tr><td>{claim.section}</td><td>{esc(claim.text)}</td><td style='background:{colour[verdict]}'>"
                     f"{verdict}</td><td>{esc(detail)}</td><td>{esc(claim.explanation)}</td></tr>")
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
