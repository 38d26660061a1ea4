"""The co-simulation (coupling) error a user can see, for any system on the master.

richardson(main_step, runs): the estimated maximum absolute error of every recorded output of
the run at main_step, from three runs of the same system at steps h1 < h2 < h3 in ratio 2 (the
run itself one of them), recorded at the same output points. The order is measured per output
from the differences of the three, not assumed:
    p = log2(max|y2 - y3| / max|y1 - y2|),   y* = y1 + (y1 - y2) / (2^p - 1),
    error of the run at h = max |y_h - y*|.
companion_steps(h, interval, max_step): the two other steps, coarser where they stay within
the largest stable step and divide the recording interval, else finer.

indicator(table, step, connections, bonds): the cheap indicator every run gets, computed after
the run from the recorded series (nothing is added to the macro step): per connection the
interface defect of linear extrapolation per macro step, y(t+h) - 2 y(t) + y(t-h) ~ h^2 y'',
estimated from the recorded second difference at the output interval scaled by (h / interval)^2
(exact when the run records every step); and per power bond (effort, flow) the energy residual
as ECCO measures it, the power the two sides disagree on, e_used f - e f_used, integrated over
the run, relative to the energy that crossed the bond.
"""
from __future__ import annotations

import math

import numpy as np

ORDER_RANGE = (0.5, 4.0)       # a measured order outside it is not in the asymptotic range: clamped
# The indicator warns above these. Measured on dlc_80 (largest defect: T_hand; residual: hand
# bond): 1 ms 9.8e-5 and 8.0e-5, 2 ms 3.9e-4 and 3.2e-4, 4 ms 1.6e-3 and 1.3e-3, where the
# error is 7.7 mm of Y and 3.5 % of the hand torque's peak.
DEFECT_WARN = 1e-3             # interface defect per macro step, of the signal's peak
ENERGY_WARN = 1e-3             # energy residual, of the energy through the bond
ENERGY_FLOOR = 1e-3            # [J] and above this: a smaller residual is no error a car shows (a
                               # short or straight run's relative residual is of nearly nothing)


def companion_steps(h: float, interval: float, max_step: float) -> tuple[float, ...]:
    """(h1, h2, h3) in ratio 2 holding h: (h, 2h, 4h) if within max_step and dividing the
    interval, else (h/2, h, 2h), else (h/4, h/2, h)."""
    def fits(s):
        n = interval / s
        return s <= max_step * (1 + 1e-9) and abs(n - round(n)) < 1e-6
    for ladder in ((h, 2 * h, 4 * h), (h / 2, h, 2 * h), (h / 4, h / 2, h)):
        if all(fits(s) for s in ladder):
            return ladder
    return (h / 4, h / 2, h)


def richardson(main_step: float, runs: dict) -> dict:
    """column -> {"max_abs", "order", "method", "steps"}; runs: step -> table (column -> array,
    with "time"), three steps in ratio 2, main_step among them. Compared at the times all three
    recorded."""
    steps = sorted(runs)
    times = [np.round(np.asarray(runs[s]["time"]) / min(steps), 6) for s in steps]
    common = set(times[0].tolist()).intersection(*[t.tolist() for t in times[1:]])
    picks = [np.isin(t, sorted(common)) for t in times]
    out = {}
    for column in runs[main_step]:
        if column == "time" or any(column not in runs[s] for s in steps):
            continue
        y1, y2, y3 = (np.asarray(runs[s][column], dtype=float)[p] for s, p in zip(steps, picks))
        d12, d23 = float(np.max(np.abs(y1 - y2), initial=0.0)), float(np.max(np.abs(y2 - y3), initial=0.0))
        if d12 == 0.0:
            out[column] = {"max_abs": 0.0, "order": None, "method": "richardson: the same at every step",
                           "steps": steps}
            continue
        measured = math.log2(d23 / d12) if d23 > 0 else ORDER_RANGE[1]
        p = min(max(measured, ORDER_RANGE[0]), ORDER_RANGE[1])
        best = y1 + (y1 - y2) / (2.0 ** p - 1.0)
        main = (y1, y2, y3)[steps.index(main_step)]
        method = "richardson" if p == measured else f"richardson, order {measured:.2f} clamped to {p:g}"
        out[column] = {"max_abs": float(np.max(np.abs(main - best))), "order": round(measured, 3),
                       "method": method, "steps": steps}
    return out


def indicator(table: dict, step: float, connections, bonds=()) -> dict:
    """{"interface_defect": {connection: {"max_abs", "of_peak"}}, "energy_residual": {bond:
    fraction}, "warnings": [...]}; connections: (source column, target column); bonds: (effort
    column, flow column, flow_is_a_rate): a flow given as an angle is differentiated."""
    t = np.asarray(table["time"], dtype=float)
    out = {"interface_defect": {}, "energy_residual": {}, "warnings": []}
    if len(t) < 3:
        return out
    interval = float(np.median(np.diff(t)))
    scale = (step / interval) ** 2

    def defect(column):
        y = np.asarray(table[column], dtype=float)
        d = np.zeros_like(y)
        d[1:-1] = (y[2:] - 2 * y[1:-1] + y[:-2]) * scale
        return y, d
    for source, target in connections:
        if source not in table:
            continue
        y, d = defect(source)
        peak = float(np.max(np.abs(y)))
        worst = float(np.max(np.abs(d)))
        of_peak = worst / peak if peak > 0 else 0.0
        out["interface_defect"][f"{source} -> {target}"] = {"max_abs": worst, "of_peak": of_peak}
    if out["interface_defect"]:
        name, worst = max(out["interface_defect"].items(), key=lambda item: item[1]["of_peak"])
        if worst["of_peak"] > DEFECT_WARN:
            out["warnings"].append(f"coupling: the interface defect of {name.split(' ')[0]} is {worst['of_peak']:.1e} "
                                   f"of its peak per macro step (above {DEFECT_WARN:g}): check with --error-estimate "
                                   "or a smaller --step")
    for effort, flow, is_rate in bonds:
        if effort not in table or flow not in table:
            continue
        e, de = defect(effort)
        f_raw = np.asarray(table[flow], dtype=float)
        f = f_raw if is_rate else np.gradient(f_raw, t)
        df = defect(flow)[1] if is_rate else np.gradient(defect(flow)[1], t)
        residual = np.abs((e - de) * f - e * (f - df))          # e_used f - e f_used
        exchanged = float(np.trapezoid(np.abs(e * f), t))
        lost = float(np.trapezoid(residual, t))
        fraction = lost / exchanged if exchanged > 0 else 0.0
        out["energy_residual"][f"{effort} x {flow}"] = fraction
        if fraction > ENERGY_WARN and lost > ENERGY_FLOOR:
            out["warnings"].append(f"coupling: the energy residual on the bond {effort} x {flow} is {fraction:.1%} "
                                   f"of the energy through it (above {ENERGY_WARN:.1%}): check with --error-estimate "
                                   "or a smaller --step")
    return out
