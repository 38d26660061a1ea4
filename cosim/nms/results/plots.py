"""PNG plots of a run: path vs road (with the ISO 3888-1 cones), desired vs actual steering
angle, torques, torque vs angle (the steering feel, thesis Fig. 16) and lateral acceleration;
for an ISO steering-feel test its own plot (plot_feel)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .cones import cone_positions
from .metrics import G, strikes


def pyplot():
    """matplotlib.pyplot on the file-only Agg backend, the one place that selects it. Imported
    on first use: a run without plots never loads matplotlib."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _save(fig, path):
    plt = pyplot()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


RUN_PLOTS = {"path": "path.png", "steering_angle": "steering_angle.png", "torques": "torques.png",
             "steering_feel": "steering_feel.png", "lateral_acceleration": "lateral_acceleration.png"}


def plot_run(data: dict, road, cones, title: str, out: Path, driver_values=None) -> list[Path]:
    plt = pyplot()
    t = data["time"]
    files = []
    fig, ax = plt.subplots(figsize=(9, 3.6))
    X = data["vehicle.X"]
    ax.plot(road.x, road.y, "c-", lw=1, label="road centre line")
    for x0, x1, yc, w in cones:
        for side in (-1, 1):
            ax.plot([x0, x1], [yc + side * w / 2] * 2, "k-", lw=1, alpha=.4)
    ax.plot(X, data["vehicle.Y"], "r-", label="vehicle CG")
    verdict = ""
    if cones:                                         # ISO 3888-1: every cone, the struck ones in red
        xy = cone_positions(cones)
        hit = strikes(data, cones, driver_values)
        ax.plot(xy[:, 0], xy[:, 1], "o", color="orange", mec="k", mew=.5, ms=4, ls="none", label="cone")
        if hit.count:
            ax.plot(hit.positions[:, 0], hit.positions[:, 1], "o", color="red", mec="darkred", ms=9, ls="none",
                    label=f"struck cone ({hit.count})")
        verdict = f" - ISO 3888-1 {'pass' if hit.count == 0 else 'fail'}, {hit.count} cone{'s' * (hit.count != 1)} struck"
    ax.set_xlim(min(X.min(), 0), X.max())
    ax.set(xlabel="X [m]", ylabel="Y [m]", title=f"{title}: path{verdict}")
    ax.legend(loc="best"); ax.grid(alpha=.3)
    files.append(out / RUN_PLOTS["path"]); _save(fig, files[-1])

    fig, ax = plt.subplots(figsize=(9, 3.6))
    ax.plot(t, data["driver.sw_angle_desired"], "m-", label="desired (after visual lag)")
    ax.plot(t, data["steering.sw_angle"], "b--", label="actual")
    ax.set(xlabel="time [s]", ylabel="steering-wheel angle [rad]", title=f"{title}: steering angle")
    ax.legend(loc="best"); ax.grid(alpha=.3)
    files.append(out / RUN_PLOTS["steering_angle"]); _save(fig, files[-1])

    fig, ax = plt.subplots(figsize=(9, 4))
    for col, label in (("driver.T_hand", "T_hand"), ("driver.T_brain", "T_brain (limited)"),
                       ("driver.T_muscle", "T_muscle"), ("driver.T_intrinsic", "T_intrinsic"),
                       ("driver.T_reflex", "T_reflex"), ("driver.T_correction", "T_correction")):
        ax.plot(t, data[col], label=label)
    ax.set(xlabel="time [s]", ylabel="torque [N m]", title=f"{title}: driver torques")
    ax.legend(loc="best", ncol=3, fontsize=8); ax.grid(alpha=.3)
    files.append(out / RUN_PLOTS["torques"]); _save(fig, files[-1])

    fig, ax = plt.subplots(figsize=(5.5, 4.5))          # thesis Fig. 16: the steering feel
    ax.plot(data["steering.sw_angle"], data["driver.T_hand"], "b-", lw=1)
    ax.set(xlabel="steering-wheel angle [rad]", ylabel="hand torque [N m]",
           title=f"{title}: torque vs angle")
    ax.grid(alpha=.3)
    files.append(out / RUN_PLOTS["steering_feel"]); _save(fig, files[-1])

    fig, ax = plt.subplots(figsize=(9, 3.6))
    ax.plot(t, data["vehicle.ay"] / G, "g-")
    ax.set(xlabel="time [s]", ylabel="a_y [g]", title=f"{title}: lateral acceleration")
    ax.grid(alpha=.3)
    files.append(out / RUN_PLOTS["lateral_acceleration"]); _save(fig, files[-1])
    return files


# -- the ISO steering-feel tests (iso_tests.py) ------------------------------------------------

FEEL_FILES = {"weave": "weave_loops.png", "step_steer": "step_response.png", "frequency_response": "bode.png",
              "steady_state_circle": "circle.png"}
PLOT_FILES = (*RUN_PLOTS.values(), *FEEL_FILES.values())     # every plot a run may write


def plot_feel(data: dict, analysis: str, metrics: dict, title: str, out: Path, window: float | None = None) -> Path:
    """The plot an ISO test is judged by: the weave's three loops (settled cycles), the step's
    time responses, the Bode plot, the circle's angle and torque against ay."""
    plt = pyplot()
    t, sw, T = data["time"], np.degrees(data["steering.sw_angle"]), data["driver.T_hand"]
    ay, r = data["vehicle.ay"] / G, np.degrees(data["vehicle.yaw_rate"])
    path = out / FEEL_FILES[analysis]
    if analysis == "weave":
        w = t >= t[-1] - window if window else slice(None)
        fig, axes = plt.subplots(1, 3, figsize=(13, 4.2))
        for ax, (x, y, xl, yl, note) in zip(axes, (
                (ay[w], T[w], "a_y [g]", "hand torque [N m]",
                 f"{metrics['torque_gradient_at_0g_Nm_per_g']:.3g} Nm/g at 0 g, {metrics['torque_at_0g_Nm']:.3g} Nm"),
                (ay[w], sw[w], "a_y [g]", "steering-wheel angle [deg]",
                 f"{metrics['steering_sensitivity_g_per_100deg']:.3g} g/100 deg"),
                (sw[w], T[w], "steering-wheel angle [deg]", "hand torque [N m]",
                 f"{metrics['on_centre_stiffness_Nm_per_deg']:.3g} Nm/deg"))):
            ax.plot(x, y, "b-", lw=1)
            ax.axhline(0, color="k", lw=.5); ax.axvline(0, color="k", lw=.5)
            ax.set(xlabel=xl, ylabel=yl, title=note); ax.grid(alpha=.3)
        fig.suptitle(f"{title}: ISO 13674-1 weave, last {metrics['cycles_used']} cycles")
    elif analysis == "step_steer":
        fig, ax = plt.subplots(figsize=(9, 4))
        for y, label in ((sw, "steering-wheel angle"), (r, "yaw rate"), (ay, "a_y")):
            ax.plot(t, y / y[-1], label=label)
        ax.axhline(0.9, color="k", lw=.5, ls=":")
        ax.set(xlabel="time [s]", ylabel="fraction of the steady value",
               title=f"{title}: ISO 7401 step, response time {metrics['response_time_s']:.3g} s, "
                     f"overshoot {metrics['overshoot_pct']:.3g} %")
        ax.legend(loc="best"); ax.grid(alpha=.3)
    elif analysis == "frequency_response":
        f = np.asarray(metrics["frequency_Hz"])
        fig, (g, p) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
        for key, label in (("yaw_rate", "yaw rate / steering-wheel angle [1/s]"),
                           ("ay", "a_y / steering-wheel angle [m/s2/rad]")):
            gain = np.asarray(metrics["yaw_rate_gain_1_per_s" if key == "yaw_rate" else "ay_gain_m_per_s2_per_rad"])
            g.loglog(f, gain / gain[0], label=label)
            p.semilogx(f, metrics[f"{key}_phase_deg"], label=label)
        g.set(ylabel="gain / gain at the lowest frequency", title=f"{title}: ISO 7401 frequency response")
        p.set(xlabel="frequency [Hz]", ylabel="phase [deg]")
        for ax in (g, p):
            ax.grid(alpha=.3, which="both"); ax.legend(loc="best", fontsize=8)
    else:
        fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4))
        a.plot(ay, sw, "b-"); a.set(xlabel="a_y [g]", ylabel="steering-wheel angle [deg]",
                                    title=f"understeer gradient {metrics['understeer_gradient_deg_per_g']:.3g} deg/g")
        b.plot(ay, T, "r-"); b.set(xlabel="a_y [g]", ylabel="hand torque [N m]",
                                   title=f"torque gradient {metrics['torque_gradient_Nm_per_g']:.3g} Nm/g")
        for ax in (a, b):
            ax.grid(alpha=.3)
        fig.suptitle(f"{title}: ISO 4138 constant speed")
    _save(fig, path)
    return path
