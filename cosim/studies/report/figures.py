"""The report's figures: the tyre characteristics (Fig. 24), the Bode plots of the internal
models (Figs. 27, 38) and the thesis figures as overlays of our runs."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from nms_models import parameters
from nms_models.internal_model import INTERNAL_MODELS, arm_steering_vehicle, make_internal_model
from nms_models.tyres import pacejka_lateral_force

from ...nms.results.metrics import G
from ...nms.results.plots import pyplot

FIGURE_RUNS = {
    "Fig. 17: feed-forward step": ["ff_step", "ff_step_original"],
    "Fig. 18: 200 N on the rack": ["rack_force_inertia_only", "rack_force_intrinsic", "rack_force_reflexes", "rack_force"],
    "Fig. 20-21: double lane change, preview gains": ["dlc_80", "dlc_80_high_gain"],
    "Fig. 23: lane keeping under 5000 N": ["lane_keeping_preview_only", "lane_keeping_relaxed", "lane_keeping_cocontracted"],
    "Fig. 25: Pacejka tyres": ["dlc_80", "dlc_80_pacejka", "dlc_80_pacejka_preview_only", "dlc_80_pacejka_cocontracted"],
    "Fig. 26: tyre stiffness unknown to the driver": ["dlc_80", "dlc_80_rear_half", "dlc_80_front_half", "dlc_80_rear_sixth"],
    "Fig. 28-29: internal models": ["dlc_80", "dlc_80_im_second_order", "dlc_80_im_zeroth_order", "dlc_80_im_vehicle_only"],
}


def tyre_figure(out: Path) -> Path:
    """Thesis Fig. 24: the linear and the Pacejka (Table 3) axle characteristics."""
    plt = pyplot()
    v = parameters.values(parameters.VEHICLE)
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
    plt = pyplot()
    arm = {k: parameters.DRIVER[k].value for k in ("J_arm", "K_cont", "B_cont", "f_act", "beta_act")}
    w = np.logspace(-1, 3, 300)
    files = []
    for name, cases in (("fig27_internal_models.png", [(k, {}) for k in INTERNAL_MODELS]),
                        ("fig38_assist.png", [("K_assist = 0", {"K_assist": 0.0}), ("K_assist = 10", {"K_assist": 10.0})])):
        fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
        for label, change in cases:
            plant = {**parameters.values(parameters.STEERING), **parameters.values(parameters.VEHICLE), **change}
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


def overlay_figures(data: dict, out: Path) -> dict:
    """One PNG per thesis figure of FIGURE_RUNS: the time series of its scenarios overlaid.
    data: scenario name -> (summary, results table)."""
    plt = pyplot()
    files = {}
    for title, names in FIGURE_RUNS.items():
        path_like = any(n.startswith(("dlc", "lane")) for n in names)
        fig, axes = plt.subplots(2, 1, figsize=(8, 6))
        for name in names:
            summary, d = data[name]
            label = f"{name} ({summary['status']})"
            if path_like:
                axes[0].plot(d["vehicle.X"], d["vehicle.Y"], label=label)
                axes[1].plot(d["time"], d["driver.T_intrinsic"] if "28" in title else d["vehicle.ay"] / G, label=label)
            else:
                axes[0].plot(d["time"], np.degrees(d["steering.sw_angle"]), label=label)
                axes[1].plot(d["time"], d["driver.T_hand"], label=label)
        if path_like:
            axes[0].set(xlabel="X [m]", ylabel="Y [m]")
            axes[1].set(xlabel="time [s]", ylabel="T_intrinsic [Nm]" if "28" in title else "a_y [g]")
        else:
            axes[0].set(xlabel="time [s]", ylabel="steering-wheel angle [deg]")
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
