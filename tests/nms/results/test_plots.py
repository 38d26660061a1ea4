"""The plots of a run (cosim/nms/results/plots.py) on made-up signals: what a steering engineer
reads off them (the tracking error, which torques are drawn where, angles in deg, the loop's
direction, the Bode legend's gain, the status of a run that did not end ok, no road where the
driver follows an imposed angle)."""
import math

import numpy as np
import pytest

from cosim.nms.results import plots
from nms_models.road import iso3888_1

N = 201


@pytest.fixture
def figures(monkeypatch):
    """file name -> the figure plot_run / plot_feel would have saved."""
    saved = {}

    def keep(fig, path):
        fig.canvas.draw()                       # legends, titles and layout as in the file
        saved[path.name] = fig
    monkeypatch.setattr(plots, "_save", keep)
    yield saved
    plots.pyplot().close("all")


def run_data(**columns):
    t = np.linspace(0, 2, N)
    angle = 0.5 * np.sin(math.pi * t)
    data = {"time": t, "vehicle.X": 20 * t, "vehicle.Y": 0 * t, "vehicle.psi": 0 * t, "vehicle.ay": 2 * np.sin(t),
            "driver.sw_angle_desired": angle, "steering.sw_angle": angle + 0.01, "driver.T_hand": 3 * np.sin(t),
            "driver.T_brain": 5 * np.sin(t), "driver.T_muscle": 4 * np.sin(t), "driver.T_intrinsic": 0.01 * np.sin(t),
            "driver.T_reflex": 0 * t, "driver.T_correction": 0 * t}
    data.update(columns)
    return data


def test_steering_angle_in_deg_with_the_tracking_error_below(figures, tmp_path):
    road, cones = iso3888_1()
    plots.plot_run(run_data(), road, cones, "x", tmp_path)
    top, error = figures["steering_angle.png"].axes
    assert top.get_ylabel() == "steering-wheel angle [deg]"
    np.testing.assert_allclose(top.lines[0].get_ydata(), np.degrees(0.5 * np.sin(math.pi * np.linspace(0, 2, N))))
    np.testing.assert_allclose(error.lines[0].get_ydata(), np.degrees(0.01))     # actual - desired
    assert error.get_title() == f"tracking error: max {np.degrees(0.01):.3g} deg, RMS {np.degrees(0.01):.3g} deg"
    assert figures["steering_feel.png"].axes[0].get_xlabel() == "steering-wheel angle [deg]"


def test_torques_small_ones_at_their_own_scale_zero_ones_named_not_drawn(figures, tmp_path):
    road, cones = iso3888_1()
    plots.plot_run(run_data(), road, cones, "x", tmp_path)
    large, small = figures["torques.png"].axes
    labels = lambda ax: [line.get_label() for line in ax.lines]
    assert labels(large) == ["T_hand", "T_brain (limited)", "T_muscle"] and labels(small) == ["T_intrinsic"]
    assert large.get_legend().get_title().get_text() == "zero throughout, not drawn: T_reflex, T_correction"
    plots.plot_run(run_data(**{"driver.T_intrinsic": np.sin(np.linspace(0, 2, N))}), road, cones, "x", tmp_path)
    assert len(figures["torques.png"].axes) == 1                                 # nothing small: one panel


def test_a_road_and_its_cones_only_where_the_driver_follows_it(figures, tmp_path):
    road, cones = iso3888_1()
    plots.plot_run(run_data(), road, cones, "x", tmp_path)
    followed = figures["path.png"].axes[0]
    assert "road centre line" in [line.get_label() for line in followed.lines]
    assert "ISO 3888-1" in followed.get_title()
    plots.plot_run(run_data(), None, cones, "weave", tmp_path)                    # an imposed angle
    robot = figures["path.png"].axes[0]
    assert [line.get_label() for line in robot.lines] == ["vehicle CG"]
    assert robot.get_title() == "weave: path (steered by an imposed angle: no road followed)"


def test_a_run_that_did_not_end_ok_says_so_on_every_plot(figures, tmp_path):
    road, cones = iso3888_1()
    plots.plot_run(run_data(), road, cones, "x", tmp_path, status="UNCONTROLLABLE at t = 1.50 s (partial run)")
    assert len(figures) == len(plots.RUN_PLOTS)
    for name, fig in figures.items():
        assert fig._suptitle.get_text() == "UNCONTROLLABLE at t = 1.50 s (partial run)", name
    figures.clear()
    plots.plot_run(run_data(), road, cones, "x", tmp_path)
    assert all(fig._suptitle is None for fig in figures.values())


def test_the_weave_loops_show_their_direction_in_time(figures, tmp_path):
    t = np.linspace(0, 15, 1501)
    data = run_data(time=t, **{"steering.sw_angle": 0.1 * np.sin(0.4 * math.pi * t),
                               "driver.T_hand": 0.1 * np.cos(0.4 * math.pi * t), "vehicle.ay": 2 * np.sin(t),
                               "vehicle.yaw_rate": 0 * t})
    metrics = {"torque_gradient_at_0g_Nm_per_g": 1.0, "torque_at_0g_Nm": 0.1, "steering_sensitivity_g_per_100deg": 3.0,
               "on_centre_stiffness_Nm_per_deg": 0.01, "cycles_used": 3}
    plots.plot_feel(data, "weave", metrics, "w", tmp_path, window=15.0)
    angle_torque = figures["weave_loops.png"].axes[2]
    arrows = [c for c in angle_torque.get_children() if hasattr(c, "arrow_patch") and c.arrow_patch is not None]
    assert len(arrows) == 6
    for a in arrows:                              # (sin, cos) runs clockwise: every head ahead of its tail
        (x0, y0), (x1, y1) = a.xyann, a.xy
        assert x0 * y1 - y0 * x1 < 0


def test_the_bode_legend_gives_the_gain_the_axis_is_normalised_by(figures, tmp_path):
    f = [0.1, 1.0, 3.0]
    metrics = {"frequency_Hz": f, "yaw_rate_gain_1_per_s": [0.5, 0.4, 0.1], "ay_gain_m_per_s2_per_rad": [10.0, 5.0, 1.0],
               "yaw_rate_phase_deg": [-5, -30, -70], "ay_phase_deg": [-10, -60, 0]}
    t = np.linspace(0, 1, 11)
    data = {"time": t, "steering.sw_angle": t, "driver.T_hand": t, "vehicle.ay": t, "vehicle.yaw_rate": t}
    plots.plot_feel(data, "frequency_response", metrics, "f", tmp_path)
    gain = figures["bode.png"].axes[0]
    assert gain.get_ylabel() == "gain / gain at 0.1 Hz [-]"
    assert [line.get_label() for line in gain.lines] == [
        "yaw rate / steering-wheel angle (1 = 50 deg/s per 100 deg)",                   # 0.5 1/s x 100 deg
        f"a_y / steering-wheel angle (1 = {10 * math.radians(100) / 9.80665:.3g} g per 100 deg)"]
    np.testing.assert_allclose(gain.lines[1].get_ydata(), [1.0, 0.5, 0.1])
