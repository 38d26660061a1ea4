"""The report's steering-feel section (beyond the thesis): the ISO tests of Table 2's car and of
the typical car with their loops, step responses, Bode plot and circle; Table 2 and the typical
car against the published weave ranges; the steering_feel sweep (feel beside the driver's
costs) and the feel-target optimisation."""
from __future__ import annotations

from pathlib import Path

from ... import resources
from ...nms.feel.analyses import PUBLISHED_RANGES
from ...nms.results.plots import FEEL_FILES, pyplot
from ...runner.summary import Status
from .. import optimize, sweep
from ..runs import Batch, RunSpec

TYPICAL = 'scenario.parameter_set="typical_car"'
# (folder under runs/, scenario, --set): each run with its plots
FEEL_RUNS = (("weave_100", "weave_100", ()), ("weave_100-typical_car", "weave_100", (TYPICAL,)),
             ("weave_100_driver", "weave_100_driver", ()), ("step_steer_80", "step_steer_80", ()),
             ("step_steer_80-typical_car", "step_steer_80", (TYPICAL,)), ("freq_response_80", "freq_response_80", ()),
             ("freq_response_80-typical_car", "freq_response_80", (TYPICAL,)),
             ("steady_state_circle", "steady_state_circle", ()),
             ("steady_state_circle-typical_car", "steady_state_circle", (TYPICAL,)))
FEEL_METRICS = ("torque_gradient_at_0g_Nm_per_g", "torque_at_0g_Nm", "torque_at_0p1g_Nm", "ay_at_0Nm_g",
                "steering_sensitivity_g_per_100deg", "angle_hysteresis_at_0g_deg", "on_centre_stiffness_Nm_per_deg",
                "torque_at_0deg_Nm")
CAR_METRICS = {"step_steer_80": ("steady_yaw_rate_gain_deg_s_per_100deg", "response_time_s", "peak_response_time_s",
                                 "overshoot_pct"),
               "freq_response_80": ("yaw_rate_bandwidth_Hz", "yaw_rate_phase_at_1Hz_deg", "ay_bandwidth_Hz",
                                    "ay_phase_at_1Hz_deg"),
               "steady_state_circle": ("understeer_gradient_deg_per_g", "torque_gradient_Nm_per_g")}


def build(out: Path, batch: Batch, steering_optima: list[dict]) -> dict:
    summaries = batch.run_into([(RunSpec(name, sets), out / "runs" / folder, True) for folder, name, sets in FEEL_RUNS])
    runs = {folder: s for (folder, _, _), s in zip(FEEL_RUNS, summaries)}
    spec = sweep.load(str(resources.SWEEPS / "steering_feel.toml"))
    rows = sweep.run(spec, batch)
    sweep.write(spec, rows, out / "steering_feel")
    target = optimize.load(str(resources.OPTIMIZATIONS / "steering_feel.toml"))
    target_optima = optimize.run(target, batch)
    optimize.write(target, target_optima, out / "optimize_steering_feel")
    return {"runs": runs, "ranges": ranges_table(runs), "cars": cars_table(runs),
            "plots": {folder: out / "runs" / folder / FEEL_FILES[s["experiment"]["analysis"]]
                      for folder, s in runs.items() if s.status is Status.OK},
            "gradient_vs_pw": gradient_against_pw(rows, steering_optima, out), "target": target_optima}


def ranges_table(runs: dict) -> list[tuple]:
    """(metric, published low-high, typical, Table 2, inside?, typical car, inside?, source)."""
    t2, typ = runs["weave_100"]["metrics"], runs["weave_100-typical_car"]["metrics"]
    out = []
    for metric in FEEL_METRICS:
        lo, hi, typical, source = PUBLISHED_RANGES.get(metric, (None, None, None, ""))
        inside = (lambda v: lo <= v <= hi) if lo is not None else (lambda v: None)
        out.append((metric, lo, hi, typical, t2.get(metric), inside(t2.get(metric)), typ.get(metric),
                    inside(typ.get(metric)), source))
    return out


def cars_table(runs: dict) -> list[tuple]:
    """(scenario, metric, Table 2, typical car) of the step steer and the circle."""
    return [(name, metric, runs[name]["metrics"].get(metric), runs[f"{name}-typical_car"]["metrics"].get(metric))
            for name, metrics in CAR_METRICS.items() for metric in metrics]


def gradient_against_pw(rows: list[dict], steering_optima: list[dict], out: Path) -> Path:
    """Per chapter-7 parameter, Table 2's car and the typical car: the weave's torque gradient
    at 0 g and the lane change's PW over the parameter, and the PW optimum of chapter 7
    (optimizations/steering.toml, the 80 km/h lane change) as a vertical line."""
    plt = pyplot()
    params = list(dict.fromkeys(r["parameter"] for r in rows))
    fig, axes = plt.subplots(1, len(params), figsize=(5 * len(params), 4))
    for ax, par in zip(axes, params):
        pw_axis = ax.twinx()
        for plant, style in (("table2", "-"), ("typical_car", "--")):
            pick = [r for r in rows if r["parameter"] == par and r["plant"] == plant]
            weave = sorted((r["value"], r.get("torque_gradient_at_0g_Nm_per_g")) for r in pick
                           if r["environment"] == "weave" and r["status"] == Status.OK)
            pw = sorted((r["value"], r.get("PW")) for r in pick if r["environment"] == "lane_change" and r["status"] == Status.OK)
            ax.plot(*zip(*weave), "b" + style + "o", ms=4, label=f"torque gradient, {plant}")
            pw_axis.plot(*zip(*pw), "r" + style + "s", ms=4, label=f"lane change PW, {plant}")
        optimum = next((o["optimum"] for o in steering_optima if o["environment"] == "dlc_80" and o["mood"] == "PW"
                        and o["parameter"] == par), None)
        if isinstance(optimum, float):
            ax.axvline(optimum, color="k", lw=1, label=f"PW optimum (ch. 7) {optimum:.3g}")
        lo, hi, typical, _ = PUBLISHED_RANGES["torque_gradient_at_0g_Nm_per_g"]
        ax.axhspan(lo, hi, color="b", alpha=0.07, label=f"published {lo:g}-{hi:g} Nm/g")
        ax.set(xlabel=par, ylabel="weave torque gradient at 0 g [Nm/g]")
        pw_axis.set_ylabel("lane change PW")
        h1, l1 = ax.get_legend_handles_labels()
        h2, l2 = pw_axis.get_legend_handles_labels()
        ax.legend(h1 + h2, l1 + l2, fontsize=7, loc="best")
        ax.grid(alpha=.3)
    fig.suptitle("Steering feel against the driver's physical work (chapter 7)")
    fig.tight_layout()
    path = out / "feel_gradient_vs_pw.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
