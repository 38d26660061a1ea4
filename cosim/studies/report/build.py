"""`cosim report [--out DIR]`: every figure, table and claim of thesis chapters 5-7 beside ours.

Runs (through the run cache and the parallel executor) the Table 6 sweep, the driver and
steering-system optimisations and the claims' scenarios; runs the figure scenarios for their
time series; the steering-feel section beyond the thesis (feel.py: the ISO tests, the
steering_feel sweep and feel-target optimisation); then draws (figures.py) and renders
(render.py) DIR/index.html and DIR/report.md.
"""
from __future__ import annotations

import time
from pathlib import Path

from ... import resources
from ...master import read_results
from .. import claims, optimize, sweep
from ..runs import Batch, RunSpec
from . import eps
from . import steering_feel as feel
from .figures import FIGURE_RUNS, bode_figures, overlay_figures, tyre_figure
from .render import render_html, render_markdown
from .table6 import compare_table6

OUTPUT_FILES = ("index.html", "report.md", "table6", "optimize_driver", "optimize_steering", "steering_feel",
                "optimize_steering_feel", "optimize_eps_boost", "runs", "*.png")
CLAIM_RUNS = ("dlc_80", "dlc_80_pacejka", "dlc_80_front_half", "dlc_80_rear_sixth", "dlc_80_im_second_order",
              "dlc_80_im_zeroth_order", "lane_keeping_preview_only", "lane_keeping_relaxed", "lane_keeping_cocontracted")


def figure_data(out: Path, batch: Batch) -> dict:
    """scenario name -> (summary, results table) of every figure scenario, run into out/runs."""
    names = list(dict.fromkeys(n for names in FIGURE_RUNS.values() for n in names))
    summaries = batch.run_into([(RunSpec(n), out / "runs" / n, False) for n in names])
    return {n: (s, read_results(out / "runs" / n / "results.csv")) for n, s in zip(names, summaries)}


def build(out: Path, batch: Batch) -> dict:
    t0 = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    # first: the figure runs are computed in any case (their time series), and their results then
    # serve the sweeps' reference runs and the claims from the cache
    series = figure_data(out, batch)
    table6 = sweep.load(str(resources.SWEEPS / "table6.toml"))
    rows = sweep.run(table6, batch)
    sweep.write(table6, rows, out / "table6")
    optima = {}
    for name in ("driver", "steering"):
        spec = optimize.load(str(resources.OPTIMIZATIONS / f"{name}.toml"))
        optima[name] = optimize.run(spec, batch)
        optimize.write(spec, optima[name], out / f"optimize_{name}")
    steering_feel = feel.build(out, batch, optima["steering"])
    eps_section = eps.build(out, batch)            # the EPS beside the linear assist
    runs = dict(zip(CLAIM_RUNS, batch.run([RunSpec(n) for n in CLAIM_RUNS])))
    verdicts = claims.evaluate({"table6": rows, "optima": optima, "runs": runs})
    bode = [tyre_figure(out)] + bode_figures(out)
    figures = overlay_figures(series, out)
    cells, counts = compare_table6(table6, rows)
    wall = time.perf_counter() - t0
    report = {"verdicts": verdicts, "counts": counts, "cells": cells, "optima": optima, "bode": bode,
              "figures": figures, "feel": steering_feel, "eps": eps_section, "lane_changes": {n: r for n, r in runs.items() if n.startswith("dlc")},
              "wall": wall, "computed": batch.computed, "cached": batch.cached,
              "coupling": {name: summary.get("coupling_indicator") for name, (summary, _) in series.items()}}
    (out / "report.md").write_text(render_markdown(report))
    (out / "index.html").write_text(render_html(report, out))
    return report
