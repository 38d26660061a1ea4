"""PNG plots of a run: path vs road, desired vs actual steering angle, torques, torque vs angle
(the steering feel, thesis Fig. 16) and lateral acceleration."""
from __future__ import annotations

from pathlib import Path

from .metrics import G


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


def plot_run(data: dict, road, cones, title: str, out: Path) -> list[Path]:
    plt = pyplot()
    t = data["time"]
    files = []
    fig, ax = plt.subplots(figsize=(9, 3.6))
    X = data["vehicle.X"]
    ax.plot(road.x, road.y, "c-", lw=1, label="road centre line")
    for x0, x1, yc, w in cones:
        for side in (-1, 1):
            ax.plot([x0, x1], [yc + side * w / 2] * 2, "k-", lw=2)
    ax.plot(X, data["vehicle.Y"], "r-", label="vehicle CG")
    ax.set_xlim(min(X.min(), 0), X.max())
    ax.set(xlabel="X [m]", ylabel="Y [m]", title=f"{title}: path")
    ax.legend(loc="best"); ax.grid(alpha=.3)
    files.append(out / "path.png"); _save(fig, files[-1])

    fig, ax = plt.subplots(figsize=(9, 3.6))
    ax.plot(t, data["driver.sw_angle_desired"], "m-", label="desired (after visual lag)")
    ax.plot(t, data["steering.sw_angle"], "b--", label="actual")
    ax.set(xlabel="time [s]", ylabel="steering-wheel angle [rad]", title=f"{title}: steering angle")
    ax.legend(loc="best"); ax.grid(alpha=.3)
    files.append(out / "steering_angle.png"); _save(fig, files[-1])

    fig, ax = plt.subplots(figsize=(9, 4))
    for col, label in (("driver.T_hand", "T_hand"), ("driver.T_brain", "T_brain (limited)"),
                       ("driver.T_muscle", "T_muscle"), ("driver.T_intrinsic", "T_intrinsic"),
                       ("driver.T_reflex", "T_reflex"), ("driver.T_correction", "T_correction")):
        ax.plot(t, data[col], label=label)
    ax.set(xlabel="time [s]", ylabel="torque [N m]", title=f"{title}: driver torques")
    ax.legend(loc="best", ncol=3, fontsize=8); ax.grid(alpha=.3)
    files.append(out / "torques.png"); _save(fig, files[-1])

    fig, ax = plt.subplots(figsize=(5.5, 4.5))          # thesis Fig. 16: the steering feel
    ax.plot(data["steering.sw_angle"], data["driver.T_hand"], "b-", lw=1)
    ax.set(xlabel="steering-wheel angle [rad]", ylabel="hand torque [N m]",
           title=f"{title}: torque vs angle")
    ax.grid(alpha=.3)
    files.append(out / "steering_feel.png"); _save(fig, files[-1])

    fig, ax = plt.subplots(figsize=(9, 3.6))
    ax.plot(t, data["vehicle.ay"] / G, "g-")
    ax.set(xlabel="time [s]", ylabel="a_y [g]", title=f"{title}: lateral acceleration")
    ax.grid(alpha=.3)
    files.append(out / "lateral_acceleration.png"); _save(fig, files[-1])
    return files
