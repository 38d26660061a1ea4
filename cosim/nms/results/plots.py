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
DRIVER_TORQUES = (("driver.T_hand", "T_hand"), ("driver.T_brain", "T_brain (limited)"), ("driver.T_muscle", "T_muscle"),
                  ("driver.T_intrinsic", "T_intrinsic"), ("driver.T_reflex", "T_reflex"),
                  ("driver.T_correction", "T_correction"))
SMALL_TORQUE = 0.01        # a driver torque below this fraction of the largest gets its own panel


def _status(fig, status: str):
    """A run that did not end ok says so on every plot, in red above the plot's own title."""
    if status:
        fig.suptitle(status, color="red", fontsize=11, fontweight="bold")


def plot_run(data: dict, road, cones, title: str, out: Path, driver_values=None, status: str = "") -> list[Path]:
    """The run's plots into out. road None: the driver followed an imposed angle (the steering
    robot, the thesis' step and rack tests), so no road or cones are drawn. status: the line a
    run that did not end ok carries on every plot (run.status_note), "" for an ok run. Angles in
    degrees (results.csv keeps radians)."""
    plt = pyplot()
    t = data["time"]
    files = []
    fig, ax = plt.subplots(figsize=(9, 3.6))
    X = data["vehicle.X"]
    if road is not None:
        ax.plot(road.x, road.y, "c-", lw=1, label="road centre line")
        for x0, x1, yc, w in cones:
            for side in (-1, 1):
                ax.plot([x0, x1], [yc + side * w / 2] * 2, "k-", lw=1, alpha=.4)
    ax.plot(X, data["vehicle.Y"], "r-", label="vehicle CG")
    verdict = "" if road is not None else " (steered by an imposed angle: no road followed)"
    if cones and road is not None:                    # ISO 3888-1: every cone, the struck ones in red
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
    _status(fig, status)
    files.append(out / RUN_PLOTS["path"]); _save(fig, files[-1])

    # desired and actual overlap within a line width in a good run: the tracking error below says how well
    desired, actual = np.degrees(data["driver.sw_angle_desired"]), np.degrees(data["steering.sw_angle"])
    error = actual - desired
    fig, (ax, e) = plt.subplots(2, 1, figsize=(9, 5), sharex=True, gridspec_kw={"height_ratios": (2, 1)})
    ax.plot(t, desired, "m-", label="desired (after visual lag)")
    ax.plot(t, actual, "b--", label="actual")
    ax.set(ylabel="steering-wheel angle [deg]", title=f"{title}: steering angle")
    ax.legend(loc="best"); ax.grid(alpha=.3)
    e.plot(t, error, "k-", lw=1)
    e.axhline(0, color="k", lw=.5)
    e.set(xlabel="time [s]", ylabel="actual - desired [deg]",
          title=f"tracking error: max {np.max(np.abs(error)):.3g} deg, RMS {np.sqrt(np.mean(error ** 2)):.3g} deg")
    e.grid(alpha=.3)
    _status(fig, status)
    files.append(out / RUN_PLOTS["steering_angle"]); _save(fig, files[-1])

    # components far below the largest would lie on its zero line: drawn below at their own scale
    peak = {label: float(np.max(np.abs(data[col]))) for col, label in DRIVER_TORQUES}
    zero = [label for label, p in peak.items() if p == 0.0]
    small = [label for label, p in peak.items() if 0.0 < p < SMALL_TORQUE * max(peak.values())]
    fig, axes = plt.subplots(2 if small else 1, 1, figsize=(9, 6 if small else 4), sharex=True, squeeze=False,
                             gridspec_kw={"height_ratios": (2, 1)} if small else None)
    for ax, labels in zip(axes[:, 0], ([k for k in peak if k not in zero + small], small)):
        for col, label in DRIVER_TORQUES:
            if label in labels:
                ax.plot(t, data[col], label=label)
        ax.set(ylabel="torque [N m]")
        if ax.lines:
            ax.legend(loc="best", ncol=3, fontsize=8, title_fontsize=8,
                      title=f"zero throughout, not drawn: {', '.join(zero)}" if zero and ax is axes[0, 0] else None)
        else:                                   # every driver torque zero: the run had nothing to steer
            ax.text(0.5, 0.5, "every driver torque is zero throughout", ha="center", transform=ax.transAxes)
        ax.grid(alpha=.3)
    axes[0, 0].set_title(f"{title}: driver torques")
    if small:
        axes[1, 0].set_title(f"below {SMALL_TORQUE:.0%} of the largest, at their own scale", fontsize=10)
    axes[-1, 0].set_xlabel("time [s]")
    _status(fig, status)
    files.append(out / RUN_PLOTS["torques"]); _save(fig, files[-1])

    fig, ax = plt.subplots(figsize=(5.5, 4.5))          # thesis Fig. 16: the steering feel
    ax.plot(actual, data["driver.T_hand"], "b-", lw=1)
    _direction_arrows(ax, actual, data["driver.T_hand"])
    ax.set(xlabel="steering-wheel angle [deg]", ylabel="hand torque [N m]",
           title=f"{title}: torque vs angle")
    ax.grid(alpha=.3)
    _status(fig, status)
    files.append(out / RUN_PLOTS["steering_feel"]); _save(fig, files[-1])

    fig, ax = plt.subplots(figsize=(9, 3.6))
    ax.plot(t, data["vehicle.ay"] / G, "g-")
    ax.set(xlabel="time [s]", ylabel="a_y [g]", title=f"{title}: lateral acceleration")
    ax.grid(alpha=.3)
    _status(fig, status)
    files.append(out / RUN_PLOTS["lateral_acceleration"]); _save(fig, files[-1])
    return files


def _direction_arrows(ax, x, y, count: int = 6, color="b"):
    """Arrowheads along a curve in the direction of time: which way a loop is run through."""
    n = len(x)
    span = max(1, n // 200)                        # a short chord: the head follows the curve's tangent
    if n <= 2 * span:
        return
    for i in np.linspace(0, n - 1 - span, count + 2, dtype=int)[1:-1]:
        ax.annotate("", xy=(x[i + span], y[i + span]), xytext=(x[i], y[i]),
                    arrowprops={"arrowstyle": "-|>", "color": color, "lw": 0, "mutation_scale": 14})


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
            _direction_arrows(ax, x, y)
            ax.axhline(0, color="k", lw=.5); ax.axvline(0, color="k", lw=.5)
            ax.set(xlabel=xl, ylabel=yl, title=note); ax.grid(alpha=.3)
        fig.suptitle(f"{title}: ISO 13674-1 weave, last {metrics['cycles_used']} cycles (arrows: direction in time)")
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
        # the gains normalised (their shapes compare); the legend gives the 1 in degrees
        per_100deg = np.radians(100.0)
        for key, label, unit, scale in (("yaw_rate", "yaw rate", "deg/s", np.degrees(per_100deg)),
                                        ("ay", "a_y", "g", per_100deg / G)):
            gain = np.asarray(metrics["yaw_rate_gain_1_per_s" if key == "yaw_rate" else "ay_gain_m_per_s2_per_rad"])
            g.loglog(f, gain / gain[0], label=f"{label} / steering-wheel angle (1 = {gain[0] * scale:.3g} {unit} "
                                               "per 100 deg)")
            p.semilogx(f, metrics[f"{key}_phase_deg"], label=f"{label} / steering-wheel angle")
        g.set(ylabel=f"gain / gain at {f[0]:g} Hz [-]", title=f"{title}: ISO 7401 frequency response")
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
